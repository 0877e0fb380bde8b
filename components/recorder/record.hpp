// The recorder's body on a node: quad-recorder runs it in a process of its
// own, quad-vehicle as a thread beside the components it records
// (docs/recording.md, docs/fleet.md#one-process-per-vehicle).
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "dds/node.hpp"

namespace quad::recorder {

struct RecordOptions {
  std::string out_dir = ".";  // DIR/recording.mcap and DIR/summary.json
  std::string topic_list;     // --topics A,B (empty: every topic)
  bool mcap = true;           // false: metrics and summary only
  // The flying components' writers are in this process: their threads call the
  // readers' listeners, so no listener may pause to batch (runtime.recorder_batch_ms).
  bool beside_writers = false;
};

// Takes --out DIR, --topics A,B and --no-mcap (with `option` as --out's
// name) out of argv into *o; returns the rest for the common parser.
std::vector<char*> take_record_args(int argc, char** argv, const char* out_option, RecordOptions* o);

// An unknown --topics name: the message (empty when every name is known).
std::string check_topics(const RecordOptions& o);

// Records until the stop request (g_stop), then writes the recording's index
// and DIR/summary.json: the flight up to the stop request (what arrives after
// it, as the components go, is not the flight's). Returns the exit code.
// on_ready: once every topic's reader exists.
int record(dds::Node& node, const RecordOptions& o, const std::function<void()>& on_ready = {});

// quad-vehicle's recorder, a thread beside the components it records.
struct BesideOptions {
  bool enabled = false;                // --record DIR
  RecordOptions record;                // its folder, --topics, --no-mcap
  std::vector<std::string> overrides;  // --record-set KEY=VALUE: the recorder's thread alone
};

// Takes --record DIR, --record-set, --topics and --no-mcap out of argv into
// *o; returns the rest for the common parser.
std::vector<char*> take_beside_args(int argc, char** argv, BesideOptions* o);

// What is wrong with them on the vehicle's profile (empty: nothing).
std::string check_beside(const BesideOptions& o, const Profile& vehicle_profile);

// Starts the recorder on a thread of its own on the vehicle's participant and
// returns once its readers exist. *exit_code: its code when the thread ends;
// one that is not 0 sets the stop request (the vehicle stops).
std::thread record_beside(const dds::NodeOptions& vehicle, const BesideOptions& o, std::shared_ptr<dds::Runtime> runtime,
                          int* exit_code);

}  // namespace quad::recorder
