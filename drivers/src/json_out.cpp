#include "vcm/drivers/json_out.hpp"

#include <charconv>
#include <cmath>
#include <stdexcept>

namespace vcm::drivers {
namespace {

constexpr char kBase64Alphabet[] =
    "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

// The length of the well-formed UTF-8 sequence at p (RFC 3629: no overlong forms, no
// surrogates, at most U+10FFFF), or 0.
size_t utf8_sequence(const unsigned char* p, size_t n) {
  const unsigned char c = p[0];
  auto cont = [&](size_t i) { return i < n && (p[i] & 0xC0) == 0x80; };
  if (c >= 0xC2 && c <= 0xDF) return cont(1) ? 2 : 0;
  if (c >= 0xE0 && c <= 0xEF) {
    if (!cont(1) || !cont(2)) return 0;
    if (c == 0xE0 && p[1] < 0xA0) return 0;   // overlong
    if (c == 0xED && p[1] >= 0xA0) return 0;  // surrogate
    return 3;
  }
  if (c >= 0xF0 && c <= 0xF4) {
    if (!cont(1) || !cont(2) || !cont(3)) return 0;
    if (c == 0xF0 && p[1] < 0x90) return 0;   // overlong
    if (c == 0xF4 && p[1] >= 0x90) return 0;  // beyond U+10FFFF
    return 4;
  }
  return 0;
}

}  // namespace

void JsonOut::misplaced_value() const {
  if (depth_ == 0) throw std::logic_error("JsonOut: a second value at the top level");
  throw std::logic_error("JsonOut: a value in an object without its key");
}

void JsonOut::push(bool object) {
  if (depth_ >= kMaxDepth) throw std::logic_error("JsonOut: nested deeper than kMaxDepth");
  before_value();
  out_->push_back(object ? '{' : '[');
  object_[depth_] = object;
  first_[depth_] = true;
  ++depth_;
}

void JsonOut::pop(bool object) {
  if (depth_ == 0 || object_[depth_ - 1] != object) {
    throw std::logic_error(object ? "JsonOut: end_object without begin_object"
                                  : "JsonOut: end_array without begin_array");
  }
  if (have_key_) throw std::logic_error("JsonOut: a key without its value");
  --depth_;
  out_->push_back(object ? '}' : ']');
  after_value();
}

JsonOut& JsonOut::begin_object() {
  push(true);
  return *this;
}
JsonOut& JsonOut::end_object() {
  pop(true);
  return *this;
}
JsonOut& JsonOut::begin_array() {
  push(false);
  return *this;
}
JsonOut& JsonOut::end_array() {
  pop(false);
  return *this;
}

JsonOut& JsonOut::key(std::string_view k) {
  if (depth_ == 0 || !object_[depth_ - 1])
    throw std::logic_error("JsonOut: a key outside an object");
  if (have_key_) throw std::logic_error("JsonOut: a key without its value");
  if (!first_[depth_ - 1]) out_->push_back(',');
  first_[depth_ - 1] = false;
  string(k);
  out_->push_back(':');
  have_key_ = true;
  return *this;
}

JsonOut& JsonOut::value(double v) {
  before_value();
  char buf[32];
  char* end = buf;
  if (!std::isfinite(v)) {
    out_->append("null");
    after_value();
    return *this;
  }
  if (v == std::trunc(v) && std::abs(v) < 1e15) {
    // A whole number: its digits (what the shortest form is below 1e15), then ".0".
    if (v == 0.0 && std::signbit(v)) *end++ = '-';
    end = std::to_chars(end, buf + sizeof buf, static_cast<int64_t>(v)).ptr;
    *end++ = '.';
    *end++ = '0';
  } else {
    end = std::to_chars(buf, buf + sizeof buf, v).ptr;
    bool fractional = false;
    for (const char* p = buf; p != end; ++p) {
      if (*p == '.' || *p == 'e') fractional = true;
    }
    if (!fractional) {
      *end++ = '.';
      *end++ = '0';
    }
  }
  out_->append(buf, end);
  after_value();
  return *this;
}

JsonOut& JsonOut::value(bool v) {
  before_value();
  out_->append(v ? "true" : "false");
  after_value();
  return *this;
}

JsonOut& JsonOut::null() {
  before_value();
  out_->append("null");
  after_value();
  return *this;
}

JsonOut& JsonOut::value(std::string_view s) {
  before_value();
  string(s);
  after_value();
  return *this;
}

void JsonOut::string(std::string_view s) {
  static constexpr char kHex[] = "0123456789abcdef";
  out_->push_back('"');
  const auto* p = reinterpret_cast<const unsigned char*>(s.data());
  const size_t n = s.size();
  size_t i = 0;
  while (i < n) {
    // A run of bytes that need no escaping goes in one append.
    size_t j = i;
    while (j < n && p[j] >= 0x20 && p[j] < 0x80 && p[j] != '"' && p[j] != '\\') ++j;
    out_->append(s.data() + i, j - i);
    i = j;
    if (i == n) break;
    const unsigned char c = p[i];
    if (c >= 0x80) {
      const size_t len = utf8_sequence(p + i, n - i);
      if (len == 0) {
        out_->append("\\ufffd");
        ++i;
      } else {
        out_->append(s.data() + i, len);
        i += len;
      }
      continue;
    }
    switch (c) {
      case '"':
        out_->append("\\\"");
        break;
      case '\\':
        out_->append("\\\\");
        break;
      case '\n':
        out_->append("\\n");
        break;
      case '\r':
        out_->append("\\r");
        break;
      case '\t':
        out_->append("\\t");
        break;
      case '\b':
        out_->append("\\b");
        break;
      case '\f':
        out_->append("\\f");
        break;
      default: {
        const char u[6] = {'\\', 'u', '0', '0', kHex[c >> 4], kHex[c & 15]};
        out_->append(u, 6);
      }
    }
    ++i;
  }
  out_->push_back('"');
}

JsonOut& JsonOut::base64(const uint8_t* p, size_t n) {
  before_value();
  const size_t start = out_->size();
  out_->resize(start + 2 + (n + 2) / 3 * 4);
  char* o = out_->data() + start;
  *o++ = '"';
  size_t i = 0;
  for (; i + 2 < n; i += 3) {
    const uint32_t v = (uint32_t{p[i]} << 16) | (uint32_t{p[i + 1]} << 8) | p[i + 2];
    *o++ = kBase64Alphabet[(v >> 18) & 63];
    *o++ = kBase64Alphabet[(v >> 12) & 63];
    *o++ = kBase64Alphabet[(v >> 6) & 63];
    *o++ = kBase64Alphabet[v & 63];
  }
  if (i < n) {
    uint32_t v = uint32_t{p[i]} << 16;
    if (i + 1 < n) v |= uint32_t{p[i + 1]} << 8;
    *o++ = kBase64Alphabet[(v >> 18) & 63];
    *o++ = kBase64Alphabet[(v >> 12) & 63];
    *o++ = i + 1 < n ? kBase64Alphabet[(v >> 6) & 63] : '=';
    *o++ = '=';
  }
  *o++ = '"';
  after_value();
  return *this;
}

}  // namespace vcm::drivers
