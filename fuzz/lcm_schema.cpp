#include "lcm_schema.hpp"

#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace kitt::fuzz {
namespace {

[[noreturn]] void schemaError(const std::string& file, const std::string& what) {
  std::fprintf(stderr, "lcm_schema: %s: %s\n", file.c_str(), what.c_str());
  std::abort();
}

std::vector<std::string> tokenize(const std::string& text) {
  std::vector<std::string> tokens;
  size_t i = 0;
  while (i < text.size()) {
    const char c = text[i];
    if (std::isspace(static_cast<unsigned char>(c)) != 0) {
      ++i;
    } else if (text.compare(i, 2, "//") == 0) {
      i = text.find('\n', i);
      if (i == std::string::npos) break;
    } else if (text.compare(i, 2, "/*") == 0) {
      i = text.find("*/", i);
      if (i == std::string::npos) break;
      i += 2;
    } else if (std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_' || c == '-') {
      size_t j = i + 1;
      while (j < text.size() && (std::isalnum(static_cast<unsigned char>(text[j])) != 0 ||
                                 text[j] == '_' || text[j] == '.')) {
        ++j;
      }
      tokens.push_back(text.substr(i, j - i));
      i = j;
    } else {
      tokens.emplace_back(1, c);
      ++i;
    }
  }
  return tokens;
}

int primitiveSize(const std::string& type, bool& integer) {
  integer = type == "int8_t" || type == "int16_t" || type == "int32_t" || type == "int64_t" ||
            type == "boolean" || type == "byte";
  if (type == "int8_t" || type == "boolean" || type == "byte") return 1;
  if (type == "int16_t") return 2;
  if (type == "int32_t" || type == "float") return 4;
  if (type == "int64_t" || type == "double") return 8;
  if (type == "string") return 0;
  return -1;
}

std::string shortName(const std::string& type) {
  const size_t dot = type.rfind('.');
  return dot == std::string::npos ? type : type.substr(dot + 1);
}

}  // namespace

struct LcmSchema::Cursor {
  Cursor(const uint8_t* d, int n) : data(d), size(n) {}
  const uint8_t* data;
  int size;
  int pos = 0;
  Walk walk = Walk::kOk;
  std::string reason;

  int remaining() const { return size - pos; }
  bool fail(Walk w, const std::string& why) {
    walk = w;
    reason = why;
    return false;
  }
  bool need(int64_t bytes, const std::string& what) {
    if (bytes > remaining()) return fail(Walk::kFails, what + ": short");
    pos += static_cast<int>(bytes);
    return true;
  }
  int64_t readSigned(int bytes) const {
    uint64_t v = 0;
    for (int k = 0; k < bytes; ++k) v = (v << 8) | data[pos + k];
    const int shift = 64 - 8 * bytes;
    return static_cast<int64_t>(v << shift) >> shift;
  }
};

LcmSchema LcmSchema::load(const std::vector<std::string>& files) {
  LcmSchema schema;
  for (const std::string& file : files) {
    std::ifstream in(file);
    if (!in) schemaError(file, "cannot read");
    std::stringstream ss;
    ss << in.rdbuf();
    const std::vector<std::string> t = tokenize(ss.str());
    size_t i = 0;
    auto expect = [&](const std::string& what) {
      if (i >= t.size() || t[i] != what) schemaError(file, "expected '" + what + "'");
      ++i;
    };
    while (i < t.size()) {
      if (t[i] == "package") {
        i += 2;
        expect(";");
        continue;
      }
      expect("struct");
      if (i >= t.size()) schemaError(file, "struct without a name");
      Struct s;
      s.name = t[i++];
      expect("{");
      while (i < t.size() && t[i] != "}") {
        if (t[i] == "const") {
          while (i < t.size() && t[i] != ";") ++i;
          expect(";");
          continue;
        }
        if (i + 1 >= t.size()) schemaError(file, "truncated member");
        Member m;
        m.type = t[i++];
        m.name = t[i++];
        m.primitive_size = primitiveSize(m.type, m.integer);
        while (i < t.size() && t[i] == "[") {
          ++i;
          if (i >= t.size()) schemaError(file, "truncated dimension");
          Dim d;
          const std::string& size = t[i++];
          if (std::isdigit(static_cast<unsigned char>(size[0])) != 0) {
            d.constant = true;
            d.value = std::strtoll(size.c_str(), nullptr, 0);
          } else {
            d.constant = false;
            for (size_t k = 0; k < s.members.size(); ++k) {
              const Member& e = s.members[k];
              if (e.name == size && e.dims.empty() && e.integer) d.member = static_cast<int>(k);
            }
            if (d.member < 0) schemaError(file, "dimension '" + size + "' is no earlier integer");
          }
          m.dims.push_back(d);
          expect("]");
        }
        expect(";");
        s.members.push_back(m);
      }
      expect("}");
      schema.structs_.push_back(s);
    }
  }
  for (Struct& s : schema.structs_) {
    for (Member& m : s.members) {
      if (m.primitive_size >= 0) continue;
      m.struct_index = schema.find(shortName(m.type));
      if (m.struct_index < 0) schemaError(s.name, "unknown type " + m.type);
    }
  }
  return schema;
}

int LcmSchema::find(const std::string& name) const {
  for (size_t i = 0; i < structs_.size(); ++i) {
    if (structs_[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

LcmSchema::Result LcmSchema::walk(int index, const uint8_t* data, int size) const {
  Cursor c(data, size);
  Result r;
  if (walkStruct(index, c)) {
    r.walk = Walk::kOk;
    r.length = c.pos;
  } else {
    r.walk = c.walk;
    r.reason = c.reason;
  }
  return r;
}

bool LcmSchema::walkStruct(int index, Cursor& c) const {
  const Struct& s = structs_[static_cast<size_t>(index)];
  std::vector<int64_t> values(s.members.size(), 0);
  for (size_t k = 0; k < s.members.size(); ++k) {
    const Member& m = s.members[k];
    const bool ok = m.dims.empty() ? walkValue(m, c, values, static_cast<int>(k))
                                   : walkArray(m, 0, values, c);
    if (!ok) {
      c.reason = s.name + "." + c.reason;
      return false;
    }
  }
  return true;
}

// One element: a primitive, a string or a nested struct. Scalar integers are kept in @p values
// (member >= 0) for later dimensions.
bool LcmSchema::walkValue(const Member& m, Cursor& c, std::vector<int64_t>& values,
                          int member) const {
  if (m.primitive_size > 0) {
    if (c.remaining() < m.primitive_size) return c.fail(Walk::kFails, m.name + ": short");
    if (m.integer && member >= 0) {
      values[static_cast<size_t>(member)] = m.type == "byte"
                                                ? static_cast<int64_t>(c.data[c.pos])
                                                : c.readSigned(m.primitive_size);
    }
    c.pos += m.primitive_size;
    return true;
  }
  if (m.primitive_size == 0) {
    // int32 length (the NUL included), then the bytes; lcm-gen checks length <= remaining and
    // then assigns length - 1 characters.
    if (c.remaining() < 4) return c.fail(Walk::kFails, m.name + ": short");
    const int64_t len = c.readSigned(4);
    c.pos += 4;
    if (len > c.remaining()) return c.fail(Walk::kFails, m.name + ": string longer than the rest");
    if (len < 1) {
      return c.fail(Walk::kFails, m.name + ": string length " + std::to_string(len) + " < 1");
    }
    c.pos += static_cast<int>(len);
    return true;
  }
  return walkStruct(m.struct_index, c);
}

bool LcmSchema::walkArray(const Member& m, size_t depth, const std::vector<int64_t>& values,
                          Cursor& c) const {
  bool constant = true;
  for (const Dim& d : m.dims) constant = constant && d.constant;
  const Dim& dim = m.dims[depth];
  const int64_t count = dim.constant ? dim.value : values[static_cast<size_t>(dim.member)];
  const std::string what = m.name + "[" + std::to_string(count) + "]";
  const bool last = depth + 1 == m.dims.size();
  // Before every `v.resize(n)` (a member-sized dimension) the guard fails the decode when n < 0
  // or n exceeds the bytes left.
  const bool guarded = !constant && !dim.constant;
  if (last && m.primitive_size > 0) {
    // `if (n) { guard; v.resize(n); decode n elements }` (variable), or decode n elements.
    if (!constant) {
      if (count == 0) return true;
      if (guarded && (count < 0 || count > c.remaining())) {
        return c.fail(Walk::kFails, what + ": count beyond the message");
      }
    }
    return c.need(count * m.primitive_size, what);
  }
  // `guard; v.resize(n);` then each element.
  if (guarded && (count < 0 || count > c.remaining())) {
    return c.fail(Walk::kFails, what + ": count beyond the message");
  }
  std::vector<int64_t> unused;
  for (int64_t a = 0; a < count; ++a) {
    const bool ok = last ? walkValue(m, c, unused, -1) : walkArray(m, depth + 1, values, c);
    if (!ok) return false;
  }
  return true;
}

}  // namespace kitt::fuzz
