// DDS-Security for one participant (docs/security.md): Fast DDS 2.9.1's
// builtin plugins PKI-DH (authentication), Access-Permissions (governance and
// per-identity permissions) and AES-GCM-GMAC (crypto), selected through the
// participant's properties. The files are those deploy/security/make_certs.sh
// makes from deploy/security/access.table:
//   <dir>/identity_ca.pem  <dir>/permissions_ca.pem  <dir>/governance.smime
//   <dir>/<identity>/cert.pem  key.pem  permissions.smime
// Fast DDS refuses bad credentials silently (a null participant, an endpoint
// that never matches): check_security() finds what it would refuse first and
// names the file and the reason.
#pragma once
#include <string>
#include <vector>

namespace eprosima::fastrtps::rtps {
class PropertyPolicy;
}

namespace quad::dds {

struct SecurityConfig {
  bool enabled = false;
  std::string dir;       // empty: default_security_dir()
  std::string identity;  // a row of the access table (the instance name by default)
  std::string log_dir;   // Fast DDS's security log (builtin.DDS_LogTopic) goes to
                         // <log_dir>/<participant name>.security.log; empty: none
};

// A fleet's vehicle's identity for a row of the access table: "<vehicle>.<row>"
// (make_certs.sh --vehicles), whose grant is the row's topics under the
// vehicle's namespace; the row itself for the single vehicle.
inline std::string vehicle_identity(const std::string& vehicle, const std::string& row) {
  return vehicle.empty() ? row : vehicle + "." + row;
}

// $QUAD_SECURITY_DIR, else runs/security of the source tree (what make_certs.sh makes by default).
std::string default_security_dir();

struct SecurityFiles {
  std::string identity_ca, permissions_ca, governance, certificate, private_key, permissions;
};
SecurityFiles security_files(const SecurityConfig& config);

// What the identity's signed permissions grant (topic patterns, fnmatch as Fast DDS matches them).
struct SecurityGrant {
  std::string subject;  // RFC 2253, as in the certificate
  std::vector<std::string> publish, subscribe;
  bool may_publish(const std::string& topic) const;
  bool may_subscribe(const std::string& topic) const;
};

// Every file present and readable; the certificate signed by the identity CA,
// in its validity period and matching its key; governance and permissions
// signed by the permissions CA; a grant for the certificate's subject that is
// valid now. Throws RuntimeError ("DDS-Security: <file>: <reason>") otherwise.
SecurityGrant check_security(const SecurityConfig& config);

// The dds.sec.* properties that select the builtin plugins and these files.
void add_security_properties(const SecurityConfig& config, const std::string& participant_name,
                             eprosima::fastrtps::rtps::PropertyPolicy& properties);

// Fast DDS logs security failures (a rejected handshake, a denied endpoint)
// through its own log, at Error level and in category SECURITY (its default
// consumer prints them on stdout, into the component's log): this keeps the
// latest too, for the error that stops start-up.
void watch_security_log();
std::string last_security_error();

}  // namespace quad::dds
