// Profile loading: YAML files and `key=value` overrides onto quad::Profile.
// Every key is declared once (config.cpp) with its type, range and unit;
// unknown keys, wrong types and out-of-range values raise ConfigError naming
// the key. No DDS, no clock.
#pragma once
#include <stdexcept>
#include <string>
#include <vector>

#include "params.hpp"

namespace quad {

// Loads `file` (may be empty: defaults) and applies `overrides` ("a.b=v").
// Throws ConfigError with a message naming the file and key.
Profile load_profile(const std::string& file, const std::vector<std::string>& overrides);

// The same from YAML text (e.g. the profile stored in a recording's metadata).
Profile load_profile_text(const std::string& yaml_text, const std::string& origin);

// Applies one "key=value" to a profile (same validation as the file).
void apply_override(Profile& profile, const std::string& assignment);

// Sets one key from its text value (YAML scalar or flow list like "[1,2,3]").
void set_key(Profile& profile, const std::string& key, const std::string& value_text);

// Sets one numeric key to `value` exactly (no text round-trip), with the same
// range checks; throws ConfigError for an unknown or non-numeric key.
void set_number(Profile& profile, const std::string& key, double value);

// A controller's gain: `key` is short ("tau1", under `prefix`, e.g.
// "gains.attitude.") or a full key. Sets it exactly (set_number); false and
// the reason (unknown key, out of range, not finite) with `profile` unchanged.
bool set_gain_key(Profile& profile, const std::string& prefix, const std::string& key, double value, std::string* reason);

// The whole profile as YAML (the copy a run folder keeps).
std::string profile_to_yaml(const Profile& profile);

// Every known key with its unit and range, one per line (for --help).
std::string describe_keys();

// A waypoint file: CSV rows "t,x,y,z[,yaw]" (header optional) or YAML
// `waypoints: [{t: .., x: .., y: .., z: .., yaw: ..}, ...]`. Throws ConfigError
// naming the file (cannot open, a bad line, no waypoints, non-finite values).
std::vector<Waypoint> read_waypoint_file(const std::string& file);

// Cross-field checks (rates divide the plant rate, window inside duration...).
void validate(const Profile& profile);

}  // namespace quad
