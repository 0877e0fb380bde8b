// A chunked, indexed MCAP writer (https://mcap.dev/spec): schemas and channels
// up front, messages in zstd-compressed chunks each followed by its message
// indexes, and at close a summary section (schemas, channels, statistics,
// chunk and metadata indexes, summary offsets) so readers can seek. After a
// crash the file holds every chunk written so far (readable by a streaming
// reader; no footer). Pure I/O library: no DDS. Errors (unwritable path,
// disk full) are reported as text, never by crashing.
#pragma once
#include <cstdint>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

namespace quad::mcap {

class McapWriter {
 public:
  ~McapWriter();
  // compression: "zstd" or "" (none). chunk_bytes: uncompressed chunk size target.
  bool open(const std::string& path, const std::string& compression, size_t chunk_bytes, std::string* error);
  uint16_t add_schema(const std::string& name, const std::string& encoding, const std::string& data);
  uint16_t add_channel(uint16_t schema_id, const std::string& topic, const std::string& message_encoding,
                       const std::map<std::string, std::string>& metadata = {});
  // Buffers one message; flushes a chunk when full. False once a write failed (see error()).
  bool write_message(uint16_t channel_id, uint32_t sequence, uint64_t log_time_ns, uint64_t publish_time_ns,
                     const uint8_t* data, size_t size);
  // Written at once, between chunks (the chunk being filled follows it): a
  // recording cut short keeps the metadata added before the cut.
  void add_metadata(const std::string& name, const std::map<std::string, std::string>& entries);
  // Flushes, writes the summary and footer. False (with error()) if anything failed.
  bool close();
  const std::string& error() const { return error_; }
  bool ok() const { return error_.empty() && file_ != nullptr; }
  uint64_t message_count() const { return message_count_; }
  uint64_t bytes_written() const { return offset_; }

 private:
  struct ChunkIndex {
    uint64_t start_time, end_time, offset, length, message_index_length, compressed_size, uncompressed_size;
    std::map<uint16_t, uint64_t> message_index_offsets;
  };
  struct Schema { uint16_t id; std::string name, encoding, data; };
  struct Channel { uint16_t id, schema_id; std::string topic, encoding; std::map<std::string, std::string> metadata; };

  bool flush_chunk();
  bool write_raw(const void* data, size_t size);
  bool write_record(uint8_t opcode, const std::string& body);
  bool write_record_parts(uint8_t opcode, const char* head, size_t head_size, const char* tail, size_t tail_size);

  FILE* file_ = nullptr;
  std::string compression_, error_;
  size_t chunk_bytes_ = 1 << 20;
  uint64_t offset_ = 0;
  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  std::vector<ChunkIndex> chunk_indexes_;
  std::vector<std::pair<uint64_t, std::pair<uint64_t, std::string>>> metadata_indexes_;  // offset, (length, name)
  // Current chunk
  std::string chunk_;
  std::string compressed_;      // the chunk compressed so far (capacity kept across chunks)
  size_t compressed_size_ = 0;  // bytes of compressed_ in use
  size_t fed_ = 0;              // bytes of chunk_ compressed and CRC'd so far
  uint32_t chunk_crc_ = 0;      // CRC-32 of chunk_ so far
  void* zstd_ = nullptr;        // ZSTD_CCtx, kept across chunks
  bool compress_pending(bool end_of_chunk);
  uint64_t chunk_start_ = UINT64_MAX, chunk_end_ = 0;
  std::map<uint16_t, std::vector<std::pair<uint64_t, uint64_t>>> chunk_message_index_;  // channel -> (time, offset)
  // Statistics
  uint64_t message_count_ = 0, start_time_ = UINT64_MAX, end_time_ = 0;
  std::map<uint16_t, uint64_t> channel_counts_;
  uint32_t data_crc_ = 0;
};

uint32_t crc32_update(uint32_t crc, const uint8_t* data, size_t size);

}  // namespace quad::mcap
