#!/usr/bin/env bash
# install_test.sh BUILD_DIR SOURCE_DIR: `cmake --install` gives a relocatable layout
# (PREFIX/bin/kitt-*, PREFIX/share/kitt/) whose executables find their data beside themselves
# (kitt/core/data_dir.hpp), carry no path of the source or build tree, and name a bad
# KITT_DATA_DIR.
set -u
build="$1" source="$2"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
fail() { echo "install_test: $*" >&2; exit 1; }

cmake --install "$build" --prefix "$tmp/prefix" >"$tmp/install.out" 2>&1 ||
  { cat "$tmp/install.out" >&2; fail "cmake --install failed"; }
for exe in kitt-sim kitt-controller kitt-learner kitt-learn kitt-fri kitt-krc-emulator \
           kitt-session kitt-logger kitt-teach kitt-info kitt-log2model kitt-netns; do
  [[ -x "$tmp/prefix/bin/$exe" ]] || fail "bin/$exe is not installed"
done
for f in robots/lwr4plus.urdf robots/lwr4plus.yaml robots/controller.yaml scenarios/batch.yaml \
         scenarios/robot_task.yaml lcmtypes/lwr_status_t.lcm; do
  [[ -f "$tmp/prefix/share/kitt/$f" ]] || fail "share/kitt/$f is not installed"
done
if [[ -e "$build/share/kitt/console/index.html" ]]; then
  [[ -x "$tmp/prefix/bin/kitt-console" ]] || fail "bin/kitt-console is not installed"
  [[ -f "$tmp/prefix/share/kitt/console/index.html" ]] || fail "the console's page is not installed"
fi

# Relocatable: the prefix moved elsewhere still finds its data, and from a working directory
# that is neither tree the default robot description is the installed one.
mv "$tmp/prefix" "$tmp/moved"
cd "$tmp" || fail "cd $tmp"
out="$(env -u KITT_DATA_DIR "$tmp/moved/bin/kitt-info" 2>&1)" || fail "kitt-info failed: $out"
grep -q "^$tmp/moved/share/kitt/robots/lwr4plus.urdf: chain" <<<"$out" ||
  fail "kitt-info did not load the installed URDF: $out"
out="$(env -u KITT_DATA_DIR "$tmp/moved/bin/kitt-sim" --lcm-url memq:// --rate 0 --duration 0.05 2>&1)" ||
  fail "the installed kitt-sim failed from $tmp: $out"

# A bad KITT_DATA_DIR is named, exit 1.
out="$(KITT_DATA_DIR="$tmp/nonexistent" "$tmp/moved/bin/kitt-info" 2>&1)"
rc=$?
[[ $rc -eq 1 ]] || fail "kitt-info with a bad KITT_DATA_DIR exited $rc: $out"
grep -q "KITT_DATA_DIR='$tmp/nonexistent' is not a directory" <<<"$out" ||
  fail "the error does not name KITT_DATA_DIR: $out"

# No path of the source or build tree outside the debug information.
for exe in "$tmp"/moved/bin/*; do
  objcopy --strip-debug "$exe" "$tmp/stripped" || fail "objcopy $exe"
  for tree in "$(realpath "$source")" "$(realpath "$build")"; do
    if grep -aqF "$tree/" "$tmp/stripped"; then
      found="$(grep -aoE "[^[:cntrl:]]*$tree/[^[:cntrl:]]*" "$tmp/stripped" | head -1)"
      hint=""
      [[ "$found" == ../* ]] && hint=" (a relative __FILE__: was this tree built by ccache with CCACHE_BASEDIR set? docs/install.md)"
      fail "$(basename "$exe") contains the path $tree/: $found$hint"
    fi
  done
done
echo "install_test: the installed layout is relocatable and carries no tree path"
