// A sequential MCAP reader for quad-report: walks the data section (chunks
// decompressed with zstd), hands out schemas, channels and messages. Tolerates
// a file cut at a chunk boundary (a recorder killed with -9: reports
// `truncated`), and rejects corrupt input with a message naming the offset.
#pragma once
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace quad::mcap {

struct McapChannel { uint16_t id = 0, schema_id = 0; std::string topic, encoding; };
struct McapMessage {
  uint16_t channel_id;
  uint32_t sequence;
  uint64_t log_time, publish_time;
  const uint8_t* data;
  size_t size;
};

struct McapReadResult {
  bool ok = false;
  bool truncated = false;          // no footer: the writer did not finish (kill -9, disk full)
  std::string error;               // set when !ok
  uint64_t messages = 0;
  std::map<std::string, std::map<std::string, std::string>> metadata;
};

// Calls on_message for every message in file order. Never throws.
McapReadResult read_mcap(const std::string& path, std::map<uint16_t, McapChannel>* channels,
                         const std::function<void(const McapChannel&, const McapMessage&)>& on_message);

}  // namespace quad::mcap
