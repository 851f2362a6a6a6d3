# Warnings and sanitizers as interface targets: every kitt target links kitt_warnings PRIVATE,
# so no global CMAKE_CXX_FLAGS are touched. (-Wnull-dereference is left out: GCC 12 reports false
# positives in inlined std::string code of CLI11 and yaml-cpp.)
add_library(kitt_warnings INTERFACE)
add_library(kitt::warnings ALIAS kitt_warnings)
target_compile_options(kitt_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wold-style-cast -Wcast-align
  -Woverloaded-virtual -Wconversion -Wsign-conversion -Wdouble-promotion
  -Wformat=2 -Wimplicit-fallthrough
  $<$<BOOL:${KITT_WERROR}>:-Werror>)

add_library(kitt_sanitizers INTERFACE)
add_library(kitt::sanitizers ALIAS kitt_sanitizers)
if(KITT_FUZZ)
  # The clang tree of the tests under ASan + UBSan and of the fuzz targets (fuzz/, preset asan):
  # coverage for libFuzzer, ASan and UBSan on every kitt target; fuzz targets add
  # -fsanitize=fuzzer (libFuzzer's main) at link, the tests link the sanitizer runtimes only.
  target_compile_options(kitt_sanitizers INTERFACE -fsanitize=fuzzer-no-link,address,undefined
    -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(kitt_sanitizers INTERFACE -fsanitize=address,undefined)
elseif(KITT_SANITIZE STREQUAL "address")
  # GCC only: -fno-sanitize=vptr. GCC 12's vptr instrumentation of a call through a pointer to
  # member function, `(subs->handler->*subs->handlerMethod)(...)` in LCM 1.3.1's
  # lcm-cpp-impl.hpp, checks a wrong pointer: "member access within null pointer" (-O1 and up) or
  # "within misaligned address 0x1" (-O0) of type LCMMHSubscription, and a segfault with the check
  # alone (docs/testing.md). The calls are sound; clang's vptr check passes them.
  target_compile_options(kitt_sanitizers INTERFACE -fsanitize=address,undefined
    $<$<CXX_COMPILER_ID:GNU>:-fno-sanitize=vptr>
    -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(kitt_sanitizers INTERFACE -fsanitize=address,undefined)
elseif(KITT_SANITIZE STREQUAL "thread")
  target_compile_options(kitt_sanitizers INTERFACE -fsanitize=thread -fno-omit-frame-pointer)
  target_link_options(kitt_sanitizers INTERFACE -fsanitize=thread)
  # The suppressions of races inside uninstrumented glib (reasons in the file).
  # (The tsan preset builds file by file: in a unity build this source joins each target's batch
  # object, which is always linked, and every library then defines the hook once more.)
  target_sources(kitt_sanitizers INTERFACE ${CMAKE_CURRENT_LIST_DIR}/tsan_suppressions.cpp)
elseif(NOT KITT_SANITIZE STREQUAL "")
  message(FATAL_ERROR "KITT_SANITIZE: expected '', 'address' or 'thread', got '${KITT_SANITIZE}'")
endif()

# kitt_options: what every kitt target links (warnings + sanitizers).
add_library(kitt_options INTERFACE)
add_library(kitt::options ALIAS kitt_options)
target_link_libraries(kitt_options INTERFACE kitt_warnings kitt_sanitizers)
# __FILE__ (the always-on checks' messages) relative to the source tree: no executable carries
# the path of the tree it was built from (kitt/core/data_dir.hpp).
target_compile_options(kitt_options INTERFACE -fmacro-prefix-map=${CMAKE_SOURCE_DIR}/=)

# kitt_setup_source(<files>): a process's main.cpp is setup code (options, configuration, wiring
# the node; every loop and every step is in the libraries), so with GCC it is compiled at -Og.
# Most of a main's compile time at -O2 is optimising CLI11's inline App code, which runs once:
# controller/src/main.cpp takes 12.2 s user at -O2 and 7.1 s at -Og (docs/testing.md). The
# option comes after the build type's -O2 on the command line, so it wins; clang's sanitizer
# tree keeps its -O1. (A file with its own options leaves the unity batch: each main is its
# executable's only source but one.)
function(kitt_setup_source)
  set_source_files_properties(${ARGN} PROPERTIES COMPILE_OPTIONS "$<$<CXX_COMPILER_ID:GNU>:-Og>")
endfunction()
