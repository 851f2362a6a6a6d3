#pragma once
/// @file
/// A reference reader of the LCM wire format driven by the .lcm files themselves (parsed at
/// start-up from lcmtypes/), used by the message fuzzer as an oracle for the generated decoders:
/// it walks an encoded message (after the 8-byte fingerprint) exactly as lcm-gen 1.3.1's C++
/// `_decodeNoHash` with kitt's bounds checks (cmake/KittLcmGuard.cmake) does, and says how many
/// bytes it takes or that the decode fails (negative array counts, counts beyond the bytes left
/// and string lengths < 1 fail too: fuzz/README.md, LCM-1).
///
/// Supports what kitt's types use: primitive members, strings, nested kitt types, arrays with
/// constant or member-sized dimensions. Not RT-safe; test code only.

#include <cstdint>
#include <string>
#include <vector>

namespace kitt::fuzz {

class LcmSchema {
 public:
  /// Outcome of walking an encoded message.
  enum class Walk : uint8_t {
    kOk,      ///< decodes; `length` bytes taken
    kFails,   ///< the generated decoder returns < 0
  };
  struct Result {
    Walk walk = Walk::kFails;
    int length = 0;       ///< kOk: bytes after the fingerprint
    std::string reason;   ///< kFails: which member
  };

  /// Parses the struct definitions of @p files (kitt's .lcm files). Aborts on syntax it does not
  /// support (so a new .lcm feature is noticed, not mis-walked).
  static LcmSchema load(const std::vector<std::string>& files);

  /// Index of the struct with short name @p name, or -1.
  int find(const std::string& name) const;

  /// Walks the struct @p index over @p size bytes (no fingerprint).
  Result walk(int index, const uint8_t* data, int size) const;

 private:
  struct Dim {
    bool constant = true;
    int64_t value = 0;  ///< constant size
    int member = -1;    ///< index of the member holding the size (same struct)
  };
  struct Member {
    std::string type;
    std::string name;
    std::vector<Dim> dims;
    int primitive_size = -1;  ///< bytes of a primitive; 0 for string; -1 for a struct
    int struct_index = -1;
    bool integer = false;
  };
  struct Struct {
    std::string name;
    std::vector<Member> members;
  };
  struct Cursor;

  bool walkStruct(int index, Cursor& c) const;
  bool walkValue(const Member& m, Cursor& c, std::vector<int64_t>& values, int member) const;
  bool walkArray(const Member& m, size_t depth, const std::vector<int64_t>& values, Cursor& c)
      const;

  std::vector<Struct> structs_;
};

}  // namespace kitt::fuzz
