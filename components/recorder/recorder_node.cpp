// quad-recorder: subscribes to every topic as raw CDR, records the chosen
// ones into MCAP (omgidl schemas, zstd chunks), counts received and lost
// samples per topic (recording.hpp), computes the flight's metrics live from
// the same bytes (flight_collector.hpp; a status line: sim time, tracking
// error, deadline misses, failsafe) and writes the run's summary.json
// (docs/recording.md#summaryjson) at exit. The body is record.hpp's, which
// quad-vehicle runs beside its components.
#include <cstdio>

#include "dds/node.hpp"
#include "record.hpp"

using namespace quad;
using namespace quad::dds;

int main(int argc, char** argv) {
  recorder::RecordOptions record;
  std::vector<char*> args = recorder::take_record_args(argc, argv, "--out", &record);  // stripped before the common parser
  const NodeOptions opts = parse_node_args(static_cast<int>(args.size()), args.data(), "quad-recorder",
      "  --out DIR        run folder: DIR/recording.mcap and DIR/summary.json (default: .)\n"
      "  --topics A,B     record only these topics (default: all of them)\n"
      "  --no-mcap        metrics and summary only\n"
      "Records every topic's CDR payload as received into MCAP (omgidl schemas, zstd chunks,\n"
      "index, summary), prints a live status line, writes DIR/summary.json at exit.");
  const std::string bad_topics = recorder::check_topics(record);  // exits 2 before anything starts
  if (!bad_topics.empty()) {
    std::fprintf(stderr, "quad-recorder: %s\n", bad_topics.c_str());
    return 2;
  }
  return run_guarded([&]() -> int {
    Node node("recorder", opts);
    return recorder::record(node, record);
  });
}
