# cmake -DDIR=<dir of lcm-gen C++ headers> -P KittLcmGuard.cmake
#
# Adds the bounds checks that lcm-gen 1.3.1's C++ decoders lack (fuzz/README.md, finding LCM-1):
# a decoder resized a vector to a count read from the message before checking that the message
# holds that many elements (a DEMONSTRATION announcing 2^31 - 1 dimension names threw
# std::bad_alloc), a negative count threw std::length_error, and a string length < 1 threw from
# std::string::assign (core_lcm_types_test, LcmDecode.*). Every such decode now returns -1 first, as the decoders do for
# any other short or malformed message:
# - before every `v.resize(this->n)`: n < 0 or n > the bytes left (every element of a kitt type
#   takes at least one byte on the wire, except an array of empty arrays, which no kitt
#   validator accepts);
# - before every string assign: a length < 1 (the encoder writes length + 1 for the NUL).
# The build fails if lcm-gen's output has a resize or string assign this does not recognise.
if(NOT DIR)
  message(FATAL_ERROR "KittLcmGuard.cmake: DIR is not set")
endif()
file(GLOB headers ${DIR}/*.hpp)
if(NOT headers)
  message(FATAL_ERROR "KittLcmGuard.cmake: no headers in ${DIR}")
endif()
set(member "this->[A-Za-z0-9_]+(\\[a[0-9]+\\])*")
foreach(header IN LISTS headers)
  file(READ ${header} text)
  if(text MATCHES "kitt: bounds")
    continue()
  endif()
  string(REGEX MATCHALL "\\.resize\\(" resizes "${text}")
  string(REGEX MATCHALL "\\.assign\\(" assigns "${text}")
  string(REGEX REPLACE
    "([ ]*)(${member})\\.resize\\(this->([A-Za-z0-9_]+)\\);"
    "\\1if(this->\\4 < 0 || this->\\4 > maxlen - pos) return -1;  // kitt: bounds\n\\1\\2.resize(this->\\4);"
    text "${text}")
  string(REGEX REPLACE
    "([ ]*)(${member})\\.assign\\(\\(\\(const char\\*\\)buf\\) \\+ offset \\+ pos, ([A-Za-z0-9_]+) +- +1\\);"
    "\\1if(\\4 < 1) return -1;  // kitt: bounds\n\\1\\2.assign(((const char*)buf) + offset + pos, \\4 - 1);"
    text "${text}")
  string(REGEX MATCHALL "kitt: bounds" guards "${text}")
  list(LENGTH resizes n_resizes)
  list(LENGTH assigns n_assigns)
  list(LENGTH guards n_guards)
  math(EXPR expected "${n_resizes} + ${n_assigns}")
  if(NOT n_guards EQUAL expected)
    message(FATAL_ERROR "KittLcmGuard.cmake: ${header}: ${n_resizes} resizes and ${n_assigns} "
                        "string assigns, but ${n_guards} guarded (lcm-gen's output changed?)")
  endif()
  file(WRITE ${header} "${text}")
endforeach()
