// Compact JSON text appended to a string, for messages written at every control step (the
// recording): no tree, no allocation beyond the string's own growth, keys in the order written.
//
// Numbers: a double as the shortest text that reads back to the same double (std::to_chars),
// with ".0" added to a whole number so that it reads back as a floating-point value, -0.0 kept;
// a non-finite double as null. Integers exactly. Strings escaped as RFC 8259 asks (quote,
// backslash, control characters); a byte that does not belong to a well-formed UTF-8 sequence is
// written as U+FFFD, so the text is always valid JSON.
//
// Misuse (a value in an object without its key, a key outside an object, an end that does not
// match its begin, nesting deeper than kMaxDepth, a second value at the top) throws
// std::logic_error.
#pragma once

#include <charconv>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <type_traits>

namespace vcm::drivers {

class JsonOut {
 public:
  static constexpr int kMaxDepth = 16;

  /// Appends to *out (which must outlive this writer); the string is not cleared.
  explicit JsonOut(std::string* out) : out_(out) {}

  JsonOut& begin_object();
  JsonOut& end_object();
  JsonOut& begin_array();
  JsonOut& end_array();
  /// The key of the next value (inside an object only).
  JsonOut& key(std::string_view k);

  JsonOut& value(double v);
  JsonOut& value(bool v);
  JsonOut& value(std::string_view s);
  JsonOut& value(const char* s) { return value(std::string_view(s)); }
  JsonOut& value(const std::string& s) { return value(std::string_view(s)); }
  template <class I, std::enable_if_t<std::is_integral_v<I> && !std::is_same_v<I, bool>, int> = 0>
  JsonOut& value(I v) {
    before_value();
    char buf[24];
    out_->append(buf, std::to_chars(buf, buf + sizeof buf, v).ptr);
    after_value();
    return *this;
  }
  JsonOut& null();
  /// The bytes as one base64 string (RFC 4648, with padding).
  JsonOut& base64(const uint8_t* data, size_t size);

  /// key(k) then value(v).
  template <class T>
  JsonOut& field(std::string_view k, const T& v) {
    key(k);
    return value(v);
  }

  /// True once the outermost value is complete.
  bool complete() const { return depth_ == 0 && wrote_top_; }

 private:
  void string(std::string_view s);
  void before_value() {
    if (depth_ == 0) {
      if (wrote_top_) misplaced_value();
      return;
    }
    if (object_[depth_ - 1]) {
      if (!have_key_) misplaced_value();
      have_key_ = false;
      return;
    }
    if (!first_[depth_ - 1]) out_->push_back(',');
    first_[depth_ - 1] = false;
  }
  void after_value() {
    if (depth_ == 0) wrote_top_ = true;
  }
  [[noreturn]] void misplaced_value() const;
  void push(bool object);
  void pop(bool object);

  std::string* out_;
  int depth_ = 0;
  bool object_[kMaxDepth] = {};
  bool first_[kMaxDepth] = {};
  bool have_key_ = false;
  bool wrote_top_ = false;
};

}  // namespace vcm::drivers
