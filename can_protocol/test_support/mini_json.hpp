// A minimal JSON reader for the test vectors (host-side test code only: uses the heap and exceptions).
// Supports objects, arrays, strings (with the standard escapes, \u only for ASCII), numbers, true/false/null.
#pragma once

#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace trunk::test {

struct JsonValue {
  enum class Type { Null, Bool, Number, String, Array, Object };
  Type type = Type::Null;
  bool boolean = false;
  double number = 0.0;
  std::string string;
  std::vector<JsonValue> array;
  std::vector<std::pair<std::string, JsonValue>> object;  // in file order

  // Member of an object; throws std::runtime_error naming the key if absent or not an object.
  const JsonValue& at(const std::string& key) const;
  const JsonValue* find(const std::string& key) const;
  bool is_number() const { return type == Type::Number; }
  bool is_string() const { return type == Type::String; }
};

// Parses the whole text; throws std::runtime_error("json: <what> at offset N") on malformed input.
JsonValue parse_json(const std::string& text);

// Reads and parses a file; throws std::runtime_error naming the file if it cannot be read.
JsonValue read_json_file(const std::string& path);

}  // namespace trunk::test
