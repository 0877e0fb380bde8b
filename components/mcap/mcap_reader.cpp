#include "mcap_reader.hpp"

#include "mcap_writer.hpp"  // crc32_update

#include <zstd.h>

#include <cstring>
#include <fstream>

namespace quad::mcap {

namespace {
constexpr uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};

struct Cursor {
  const uint8_t* p;
  const uint8_t* end;
  bool fail = false;
  bool need(size_t n) { if (static_cast<size_t>(end - p) < n) { fail = true; return false; } return true; }
  uint8_t u8() { if (!need(1)) return 0; return *p++; }
  uint16_t u16() { uint16_t v = 0; if (need(2)) { std::memcpy(&v, p, 2); p += 2; } return v; }
  uint32_t u32() { uint32_t v = 0; if (need(4)) { std::memcpy(&v, p, 4); p += 4; } return v; }
  uint64_t u64() { uint64_t v = 0; if (need(8)) { std::memcpy(&v, p, 8); p += 8; } return v; }
  std::string str() { const uint32_t n = u32(); if (!need(n)) return ""; std::string s(reinterpret_cast<const char*>(p), n); p += n; return s; }
  std::map<std::string, std::string> map() {
    const uint32_t n = u32();
    std::map<std::string, std::string> m;
    if (!need(n)) return m;
    Cursor inner{p, p + n};
    while (inner.p < inner.end && !inner.fail) { auto k = inner.str(); m[k] = inner.str(); }
    fail |= inner.fail;
    p += n;
    return m;
  }
};

// `c` walks records that start at file offset `offset` (a top-level record)
// or inside a chunk (offsets then name the chunk's own bytes).
bool walk(Cursor c, bool top_level, McapReadResult* r, std::map<uint16_t, McapChannel>* channels,
          const std::function<void(const McapChannel&, const McapMessage&)>& on_message, uint64_t offset,
          bool* footer) {
  const uint8_t* const file_start = c.p;
  while (c.p < c.end) {
    const uint8_t* record_start = c.p;
    const uint8_t op = c.u8();
    const uint64_t len = c.u64();
    if (c.fail || len > static_cast<uint64_t>(c.end - c.p)) {
      if (top_level) { r->truncated = true; return true; }  // cut mid-record: keep what was read
      r->error = "corrupt chunk: record overruns the chunk at offset " + std::to_string(offset + (record_start - file_start));
      return false;
    }
    Cursor body{c.p, c.p + len};
    c.p += len;
    switch (op) {
      case 0x04: {  // Channel
        McapChannel ch;
        ch.id = body.u16();
        ch.schema_id = body.u16();
        ch.topic = body.str();
        ch.encoding = body.str();
        (*channels)[ch.id] = ch;
        break;
      }
      case 0x05: {  // Message
        McapMessage m;
        m.channel_id = body.u16();
        m.sequence = body.u32();
        m.log_time = body.u64();
        m.publish_time = body.u64();
        if (body.fail) { r->error = "corrupt message record at offset " + std::to_string(offset + (record_start - file_start)); return false; }
        m.data = body.p;
        m.size = static_cast<size_t>(body.end - body.p);
        auto it = channels->find(m.channel_id);
        if (it == channels->end()) { r->error = "message on unknown channel " + std::to_string(m.channel_id); return false; }
        ++r->messages;
        on_message(it->second, m);
        break;
      }
      case 0x06: {  // Chunk
        body.u64(); body.u64();
        const uint64_t uncompressed_size = body.u64();
        const uint32_t crc = body.u32();
        const std::string compression = body.str();
        const uint64_t size = body.u64();
        if (body.fail || !body.need(size)) { r->error = "corrupt chunk header at offset " + std::to_string(offset + (record_start - file_start)); return false; }
        std::vector<uint8_t> plain;
        if (compression.empty()) {
          plain.assign(body.p, body.p + size);
        } else if (compression == "zstd") {
          if (uncompressed_size > (1ull << 32)) { r->error = "implausible chunk size"; return false; }
          plain.resize(uncompressed_size);
          const size_t n = ZSTD_decompress(plain.data(), plain.size(), body.p, size);
          if (ZSTD_isError(n) || n != uncompressed_size) {
            r->error = "corrupt zstd chunk at offset " + std::to_string(offset + (record_start - file_start));
            return false;
          }
        } else {
          r->error = "unsupported chunk compression '" + compression + "'";
          return false;
        }
        if (crc != 0 && crc32_update(0, plain.data(), plain.size()) != crc) {
          r->error = "corrupt chunk at offset " + std::to_string(offset + (record_start - file_start)) + " (CRC mismatch)";
          return false;
        }
        if (!walk(Cursor{plain.data(), plain.data() + plain.size()}, false, r, channels, on_message, 0, footer)) return false;
        break;
      }
      case 0x0C: {  // Metadata
        const std::string name = body.str();
        r->metadata[name] = body.map();
        break;
      }
      case 0x0F:  // Data End: the summary section follows; we have everything
        if (top_level) { *footer = true; return true; }
        break;
      default: break;  // header, schema, indexes: not needed for a sequential read
    }
  }
  return true;
}
}  // namespace

// Reads one top-level record at a time (a chunk is the largest): memory is
// bounded by the largest chunk, whatever the file's size.
McapReadResult read_mcap(const std::string& path, std::map<uint16_t, McapChannel>* channels,
                         const std::function<void(const McapChannel&, const McapMessage&)>& on_message) {
  McapReadResult r;
  std::ifstream in(path, std::ios::binary);
  if (!in) { r.error = "cannot open '" + path + "'"; return r; }
  in.seekg(0, std::ios::end);
  const uint64_t file_size = static_cast<uint64_t>(in.tellg());
  in.seekg(0);
  uint8_t magic[8] = {};
  if (file_size < 8 || !in.read(reinterpret_cast<char*>(magic), 8) || std::memcmp(magic, kMagic, 8) != 0) {
    r.error = "'" + path + "' is not an MCAP file (bad magic)";
    return r;
  }
  bool footer = false;
  std::vector<uint8_t> record;
  uint64_t offset = 8;
  while (!footer && offset < file_size) {
    uint8_t head[9];
    if (file_size - offset < sizeof head || !in.read(reinterpret_cast<char*>(head), sizeof head)) { r.truncated = true; break; }
    uint64_t len = 0;
    std::memcpy(&len, head + 1, 8);
    if (len > file_size - offset - sizeof head) { r.truncated = true; break; }  // cut mid-record: keep what was read
    record.resize(sizeof head + len);
    std::memcpy(record.data(), head, sizeof head);
    if (!in.read(reinterpret_cast<char*>(record.data() + sizeof head), static_cast<std::streamsize>(len))) { r.truncated = true; break; }
    if (!walk(Cursor{record.data(), record.data() + record.size()}, true, &r, channels, on_message, offset, &footer)) return r;
    offset += sizeof head + len;
  }
  r.truncated = r.truncated || !footer;
  r.ok = true;
  return r;
}

}  // namespace quad::mcap
