// Decoding a sample's serialized CDR bytes (encapsulation header included, as
// recorded in MCAP and as RawReader receives them) into its IDL type, without
// allocating: one place for the recorder (live) and quad-report (files).
#pragma once
#include <cstddef>
#include <cstdint>

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastcdr/exceptions/Exception.h>

namespace quad::dds {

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

}  // namespace quad::dds
