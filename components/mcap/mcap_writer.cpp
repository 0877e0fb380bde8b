#include "mcap_writer.hpp"

#include <zstd.h>

#include <array>
#include <cerrno>
#include <cstring>

namespace quad::mcap {

namespace {
constexpr uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};
enum Op : uint8_t {
  kHeader = 0x01, kFooter = 0x02, kSchema = 0x03, kChannel = 0x04, kMessage = 0x05, kChunk = 0x06,
  kMessageIndex = 0x07, kChunkIndex = 0x08, kStatistics = 0x0B, kMetadata = 0x0C, kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E, kDataEnd = 0x0F
};

void put_u8(std::string& b, uint8_t v) { b.push_back(static_cast<char>(v)); }
void put_u16(std::string& b, uint16_t v) { for (int i = 0; i < 2; ++i) b.push_back(static_cast<char>(v >> (8 * i))); }
void put_u32(std::string& b, uint32_t v) { for (int i = 0; i < 4; ++i) b.push_back(static_cast<char>(v >> (8 * i))); }
void put_u64(std::string& b, uint64_t v) { for (int i = 0; i < 8; ++i) b.push_back(static_cast<char>(v >> (8 * i))); }
void put_str(std::string& b, const std::string& s) { put_u32(b, static_cast<uint32_t>(s.size())); b += s; }
void put_map(std::string& b, const std::map<std::string, std::string>& m) {
  std::string inner;
  for (const auto& [k, v] : m) { put_str(inner, k); put_str(inner, v); }
  put_u32(b, static_cast<uint32_t>(inner.size()));
  b += inner;
}
std::string record(uint8_t op, const std::string& body) {
  std::string r;
  put_u8(r, op);
  put_u64(r, body.size());
  r += body;
  return r;
}

const std::array<uint32_t, 256>& crc_table() {
  static const std::array<uint32_t, 256> t = [] {
    std::array<uint32_t, 256> table{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      table[i] = c;
    }
    return table;
  }();
  return t;
}
}  // namespace

uint32_t crc32_update(uint32_t crc, const uint8_t* data, size_t size) {
  const auto& t = crc_table();
  crc = ~crc;
  for (size_t i = 0; i < size; ++i) crc = t[(crc ^ data[i]) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

McapWriter::~McapWriter() {
  if (file_) std::fclose(file_);
  if (zstd_) ZSTD_freeCCtx(static_cast<ZSTD_CCtx*>(zstd_));
}

bool McapWriter::write_raw(const void* data, size_t size) {
  if (!file_) return false;
  if (std::fwrite(data, 1, size, file_) != size) {
    if (error_.empty()) error_ = std::string("write failed: ") + std::strerror(errno);
    return false;
  }
  offset_ += size;
  return true;
}

bool McapWriter::write_record(uint8_t opcode, const std::string& body) {
  return write_record_parts(opcode, body.data(), body.size(), nullptr, 0);
}

// A record whose body is head + tail, written in place (a chunk's compressed
// bytes are not copied into a record string first).
bool McapWriter::write_record_parts(uint8_t opcode, const char* head, size_t head_size, const char* tail, size_t tail_size) {
  std::string prefix;
  put_u8(prefix, opcode);
  put_u64(prefix, head_size + tail_size);
  for (const auto& [data, size] : {std::pair<const char*, size_t>{prefix.data(), prefix.size()}, {head, head_size}, {tail, tail_size}}) {
    if (size == 0) continue;
    data_crc_ = crc32_update(data_crc_, reinterpret_cast<const uint8_t*>(data), size);
    if (!write_raw(data, size)) return false;
  }
  return true;
}

bool McapWriter::open(const std::string& path, const std::string& compression, size_t chunk_bytes, std::string* error) {
  compression_ = compression;
  chunk_bytes_ = chunk_bytes;
  if (compression_ == "zstd") {
    // Context and output buffer made once, used by every chunk.
    zstd_ = ZSTD_createCCtx();
    if (!zstd_) {
      error_ = "zstd: cannot create a compression context";
      if (error) *error = error_;
      return false;
    }
    ZSTD_CCtx_setParameter(static_cast<ZSTD_CCtx*>(zstd_), ZSTD_c_compressionLevel, 1);
    compressed_.resize(ZSTD_compressBound(chunk_bytes_) + ZSTD_CStreamOutSize());
  }
  file_ = std::fopen(path.c_str(), "wb");
  if (!file_) {
    error_ = "cannot open '" + path + "' for writing: " + std::strerror(errno);
    if (error) *error = error_;
    return false;
  }
  data_crc_ = crc32_update(0, kMagic, sizeof kMagic);
  write_raw(kMagic, sizeof kMagic);
  std::string h;
  put_str(h, "");  // profile: none (omgidl/cdr is given per schema and channel)
  put_str(h, "quad-dds-testbed");
  write_record(kHeader, h);
  if (!error_.empty() && error) *error = error_;
  return error_.empty();
}

uint16_t McapWriter::add_schema(const std::string& name, const std::string& encoding, const std::string& data) {
  const uint16_t id = static_cast<uint16_t>(schemas_.size() + 1);
  schemas_.push_back({id, name, encoding, data});
  std::string b;
  put_u16(b, id);
  put_str(b, name);
  put_str(b, encoding);
  put_str(b, data);
  write_record(kSchema, b);
  return id;
}

uint16_t McapWriter::add_channel(uint16_t schema_id, const std::string& topic, const std::string& encoding,
                                 const std::map<std::string, std::string>& metadata) {
  const uint16_t id = static_cast<uint16_t>(channels_.size() + 1);
  channels_.push_back({id, schema_id, topic, encoding, metadata});
  std::string b;
  put_u16(b, id);
  put_u16(b, schema_id);
  put_str(b, topic);
  put_str(b, encoding);
  put_map(b, metadata);
  write_record(kChannel, b);
  return id;
}

bool McapWriter::write_message(uint16_t channel, uint32_t seq, uint64_t log_time, uint64_t publish_time,
                               const uint8_t* data, size_t size) {
  if (!ok()) return false;
  chunk_message_index_[channel].push_back({log_time, chunk_.size()});
  put_u8(chunk_, kMessage);
  put_u64(chunk_, 2 + 4 + 8 + 8 + size);
  put_u16(chunk_, channel);
  put_u32(chunk_, seq);
  put_u64(chunk_, log_time);
  put_u64(chunk_, publish_time);
  chunk_.append(reinterpret_cast<const char*>(data), size);
  if (!compress_pending(false)) return false;
  chunk_start_ = std::min(chunk_start_, log_time);
  chunk_end_ = std::max(chunk_end_, log_time);
  start_time_ = std::min(start_time_, log_time);
  end_time_ = std::max(end_time_, log_time);
  ++message_count_;
  ++channel_counts_[channel];
  // Size or 1 s of log time: after a kill -9 at most a second is lost.
  if (chunk_.size() >= chunk_bytes_ || chunk_end_ - chunk_start_ >= 1000000000ull) return flush_chunk();
  return true;
}

// The chunk is compressed (and its CRC computed) as messages arrive, a few kB
// per recorder tick: compressing a whole 1 MB chunk at once was a ~5-10 ms
// burst of CPU that delayed the plant's ticks on a shared CPU past its
// catch-up limit. Buffers and the zstd context are kept across chunks.
bool McapWriter::compress_pending(bool end_of_chunk) {
  const char* fresh = chunk_.data() + fed_;
  const size_t fresh_size = chunk_.size() - fed_;
  chunk_crc_ = crc32_update(chunk_crc_, reinterpret_cast<const uint8_t*>(fresh), fresh_size);
  fed_ = chunk_.size();
  if (!zstd_) return true;  // uncompressed chunks
  ZSTD_inBuffer in{fresh, fresh_size, 0};
  while (true) {
    if (compressed_size_ + ZSTD_CStreamOutSize() > compressed_.size()) compressed_.resize(compressed_.size() * 2);  // rare
    ZSTD_outBuffer out{compressed_.data(), compressed_.size(), compressed_size_};
    const size_t left = ZSTD_compressStream2(static_cast<ZSTD_CCtx*>(zstd_), &out, &in, end_of_chunk ? ZSTD_e_end : ZSTD_e_continue);
    if (ZSTD_isError(left)) { error_ = std::string("zstd: ") + ZSTD_getErrorName(left); return false; }
    compressed_size_ = out.pos;
    if (end_of_chunk ? left == 0 : in.pos == in.size) return true;
  }
}

bool McapWriter::flush_chunk() {
  if (chunk_.empty()) return ok();
  if (!compress_pending(true)) return false;
  const char* payload_data = zstd_ ? compressed_.data() : chunk_.data();
  const size_t payload_size = zstd_ ? compressed_size_ : chunk_.size();
  std::string b;
  put_u64(b, chunk_start_);
  put_u64(b, chunk_end_);
  put_u64(b, chunk_.size());
  put_u32(b, chunk_crc_);
  put_str(b, compression_);
  put_u64(b, payload_size);
  ChunkIndex ci{};
  ci.start_time = chunk_start_;
  ci.end_time = chunk_end_;
  ci.offset = offset_;
  ci.compressed_size = payload_size;
  ci.uncompressed_size = chunk_.size();
  if (!write_record_parts(kChunk, b.data(), b.size(), payload_data, payload_size)) return false;
  ci.length = offset_ - ci.offset;
  const uint64_t index_start = offset_;
  for (const auto& [channel, entries] : chunk_message_index_) {
    std::string m;
    put_u16(m, channel);
    put_u32(m, static_cast<uint32_t>(entries.size() * 16));
    for (const auto& [t, off] : entries) { put_u64(m, t); put_u64(m, off); }
    ci.message_index_offsets[channel] = offset_;
    write_record(kMessageIndex, m);
  }
  ci.message_index_length = offset_ - index_start;
  chunk_indexes_.push_back(ci);
  chunk_.clear();
  fed_ = 0;
  compressed_size_ = 0;
  chunk_crc_ = 0;
  chunk_message_index_.clear();
  chunk_start_ = UINT64_MAX;
  chunk_end_ = 0;
  std::fflush(file_);  // what a kill -9 leaves behind ends at a chunk boundary
  return ok();
}

void McapWriter::add_metadata(const std::string& name, const std::map<std::string, std::string>& entries) {
  if (!file_) return;
  std::string b;
  put_str(b, name);
  put_map(b, entries);
  const uint64_t at = offset_;
  write_record(kMetadata, b);
  metadata_indexes_.push_back({at, {offset_ - at, name}});
}

bool McapWriter::close() {
  if (!file_) return false;
  flush_chunk();
  std::string de;
  put_u32(de, data_crc_);
  write_raw(record(kDataEnd, de).data(), 1 + 8 + 4);
  // ---- summary section
  const uint64_t summary_start = offset_;
  std::string summary;
  struct Group { uint8_t op; uint64_t start, length; };
  std::vector<Group> groups;
  auto group = [&](uint8_t op, const std::vector<std::string>& bodies) {
    if (bodies.empty()) return;
    const uint64_t start = summary_start + summary.size();
    for (const auto& body : bodies) summary += record(op, body);
    groups.push_back({op, start, summary_start + summary.size() - start});
  };
  std::vector<std::string> bodies;
  for (const auto& s : schemas_) {
    std::string b; put_u16(b, s.id); put_str(b, s.name); put_str(b, s.encoding); put_str(b, s.data); bodies.push_back(b);
  }
  group(kSchema, bodies);
  bodies.clear();
  for (const auto& c : channels_) {
    std::string b; put_u16(b, c.id); put_u16(b, c.schema_id); put_str(b, c.topic); put_str(b, c.encoding); put_map(b, c.metadata);
    bodies.push_back(b);
  }
  group(kChannel, bodies);
  {
    std::string b;
    put_u64(b, message_count_);
    put_u16(b, static_cast<uint16_t>(schemas_.size()));
    put_u32(b, static_cast<uint32_t>(channels_.size()));
    put_u32(b, 0);  // attachments
    put_u32(b, static_cast<uint32_t>(metadata_indexes_.size()));
    put_u32(b, static_cast<uint32_t>(chunk_indexes_.size()));
    put_u64(b, message_count_ ? start_time_ : 0);
    put_u64(b, message_count_ ? end_time_ : 0);
    std::string counts;
    for (const auto& [ch, n] : channel_counts_) { put_u16(counts, ch); put_u64(counts, n); }
    put_u32(b, static_cast<uint32_t>(counts.size()));
    b += counts;
    group(kStatistics, {b});
  }
  bodies.clear();
  for (const auto& ci : chunk_indexes_) {
    std::string b;
    put_u64(b, ci.start_time);
    put_u64(b, ci.end_time);
    put_u64(b, ci.offset);
    put_u64(b, ci.length);
    std::string offs;
    for (const auto& [ch, off] : ci.message_index_offsets) { put_u16(offs, ch); put_u64(offs, off); }
    put_u32(b, static_cast<uint32_t>(offs.size()));
    b += offs;
    put_u64(b, ci.message_index_length);
    put_str(b, compression_);
    put_u64(b, ci.compressed_size);
    put_u64(b, ci.uncompressed_size);
    bodies.push_back(b);
  }
  group(kChunkIndex, bodies);
  bodies.clear();
  for (const auto& [off, lenname] : metadata_indexes_) {
    std::string b; put_u64(b, off); put_u64(b, lenname.first); put_str(b, lenname.second); bodies.push_back(b);
  }
  group(kMetadataIndex, bodies);
  const uint64_t summary_offset_start = summary_start + summary.size();
  for (const auto& g : groups) {
    std::string b; put_u8(b, g.op); put_u64(b, g.start); put_u64(b, g.length);
    summary += record(kSummaryOffset, b);
  }
  write_raw(summary.data(), summary.size());
  // Footer: the summary CRC covers the summary section and the footer up to the CRC field.
  std::string footer_head;
  put_u8(footer_head, kFooter);
  put_u64(footer_head, 8 + 8 + 4);
  put_u64(footer_head, summary.empty() ? 0 : summary_start);
  put_u64(footer_head, summary_offset_start);
  uint32_t crc = crc32_update(0, reinterpret_cast<const uint8_t*>(summary.data()), summary.size());
  crc = crc32_update(crc, reinterpret_cast<const uint8_t*>(footer_head.data()), footer_head.size());
  put_u32(footer_head, crc);
  write_raw(footer_head.data(), footer_head.size());
  write_raw(kMagic, sizeof kMagic);
  if (std::fclose(file_) != 0 && error_.empty()) error_ = std::string("close failed: ") + std::strerror(errno);
  file_ = nullptr;
  return error_.empty();
}

}  // namespace quad::mcap
