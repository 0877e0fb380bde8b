// quadsim's recording: the same topics, types and MCAP layout as
// quad-recorder (CDR payloads serialized by the generated types, omgidl
// schemas), with logTime = publishTime = sim time. One report path
// (quad-report) then serves both modes.
#pragma once
#include <memory>
#include <string>

#include "../../components/common/params.hpp"
#include "simulation.hpp"

namespace quad::sim {

class McapSink {
 public:
  McapSink();
  ~McapSink();
  // Throws std::runtime_error with the path on failure.
  void open(const std::string& path, const Profile& profile);
  void write(const TickRecord& r);  // the topics that would have published this tick
  void close(const MetricsSummary& summary);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace quad::sim
