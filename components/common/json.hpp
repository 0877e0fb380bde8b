// Minimal JSON writer for summaries and benchmark results (no I/O here; the
// caller writes the string). Keys keep insertion order.
#pragma once
#include <cmath>
#include <cstdio>
#include <string>

namespace quad {

class JsonWriter {
 public:
  JsonWriter& begin_object(const char* key = nullptr) { prefix(key); out_ += '{'; first_ = true; return *this; }
  JsonWriter& end_object() { out_ += '}'; first_ = false; return *this; }
  JsonWriter& begin_array(const char* key = nullptr) { prefix(key); out_ += '['; first_ = true; return *this; }
  JsonWriter& end_array() { out_ += ']'; first_ = false; return *this; }
  JsonWriter& value(const char* key, double v) {
    prefix(key);
    if (!std::isfinite(v)) { out_ += "null"; return *this; }
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", v);
    out_ += buf;
    return *this;
  }
  JsonWriter& value(const char* key, long long v) { prefix(key); out_ += std::to_string(v); return *this; }
  JsonWriter& value(const char* key, unsigned long long v) { prefix(key); out_ += std::to_string(v); return *this; }
  JsonWriter& value(const char* key, int v) { return value(key, static_cast<long long>(v)); }
  JsonWriter& value(const char* key, long v) { return value(key, static_cast<long long>(v)); }
  JsonWriter& value(const char* key, unsigned long v) { return value(key, static_cast<unsigned long long>(v)); }
  JsonWriter& value(const char* key, bool v) { prefix(key); out_ += v ? "true" : "false"; return *this; }
  JsonWriter& null_value(const char* key) { prefix(key); out_ += "null"; return *this; }
  JsonWriter& value(const char* key, const std::string& v) { prefix(key); quote(v); return *this; }
  JsonWriter& value(const char* key, const char* v) { return value(key, std::string(v)); }
  const std::string& str() const { return out_; }

 private:
  void prefix(const char* key) {
    if (!first_) out_ += ", ";
    first_ = false;
    if (key) { quote(key); out_ += ": "; }
  }
  void quote(const std::string& s) {
    out_ += '"';
    for (char c : s) {
      if (c == '"' || c == '\\') { out_ += '\\'; out_ += c; }
      else if (c == '\n') out_ += "\\n";
      else if (static_cast<unsigned char>(c) < 0x20) { char b[8]; std::snprintf(b, sizeof b, "\\u%04x", c); out_ += b; }
      else out_ += c;
    }
    out_ += '"';
  }
  std::string out_;
  bool first_ = true;
};

}  // namespace quad
