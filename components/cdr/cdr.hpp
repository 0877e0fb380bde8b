// A sample's serialized CDR bytes (encapsulation header included, as recorded
// in MCAP and as RawReader receives them) to and from its IDL type, with
// fastcdr alone (no Fast DDS): one place for the recorder (live), quad-report
// (files) and quadsim's recording sink. Neither allocates.
#pragma once
#include <cstddef>
#include <cstdint>
#include <cstring>

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastcdr/exceptions/Exception.h>

namespace quad::cdr {

// The header fields every sample starts with (StampHeader), read straight from
// the CDR bytes: little-endian CDR, offsets after the 4-byte encapsulation.
struct RawHeader { uint64_t seq = 0; int64_t stamp_ns = 0; double sim_time = 0.0; };
inline bool parse_header(const uint8_t* bytes, size_t size, RawHeader* h) {
  if (size < 4 + 24 || bytes[1] != 0x01) return false;  // CDR_LE only (what fastddsgen writes here)
  std::memcpy(&h->seq, bytes + 4, 8);
  std::memcpy(&h->stamp_ns, bytes + 12, 8);
  std::memcpy(&h->sim_time, bytes + 20, 8);
  return true;
}

// T: a fastddsgen type (has deserialize(Cdr&)). False on short or malformed input.
template <typename T> bool decode_cdr(const uint8_t* bytes, size_t size, T* out) {
  if (size < 4) return false;
  eprosima::fastcdr::FastBuffer buffer(reinterpret_cast<char*>(const_cast<uint8_t*>(bytes)), size);
  eprosima::fastcdr::Cdr cdr(buffer, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN, eprosima::fastcdr::Cdr::DDS_CDR);
  try {
    cdr.read_encapsulation();
    out->deserialize(cdr);
  } catch (const eprosima::fastcdr::exception::Exception&) {
    return false;
  }
  return true;
}

// The bytes Fast DDS's generated PubSubType::serialize writes (encapsulation
// + CDR body, host endianness) into `bytes`; their count, 0 when they do not fit.
template <typename T> size_t encode_cdr(const T& msg, uint8_t* bytes, size_t capacity) {
  eprosima::fastcdr::FastBuffer buffer(reinterpret_cast<char*>(bytes), capacity);
  eprosima::fastcdr::Cdr cdr(buffer, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN, eprosima::fastcdr::Cdr::DDS_CDR);
  try {
    cdr.serialize_encapsulation();
    msg.serialize(cdr);
  } catch (const eprosima::fastcdr::exception::Exception&) {
    return 0;
  }
  return cdr.getSerializedDataLength();
}

}  // namespace quad::cdr
