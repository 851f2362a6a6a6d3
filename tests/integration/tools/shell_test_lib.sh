# What the shell-driven process tests share (sourced as `source shell_test_lib.sh BIN_DIR "$0"
# "$@"`): the test re-executed inside a private network namespace (kitt-netns: loopback with
# multicast; root), a temporary folder ($tmp), its processes ($pids) killed and the folder
# removed on exit, and a deadline-based wait.
if [[ -z "${KITT_PRIVATE_NETNS:-}" ]]; then
  bin_dir="$1"; shift
  exec "$bin_dir/kitt-netns" bash "$@"  # tools/harness: the namespace with udpm on loopback
fi

url='udpm://239.255.76.67:7667?ttl=0'
tmp="$(mktemp -d)"
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$tmp"
}
trap cleanup EXIT

# Polls a condition every 0.1 s until it holds or the deadline (s) passes.
wait_for() {
  local deadline=$(( $(date +%s) + $1 )); shift
  until "$@"; do
    (( $(date +%s) < deadline )) || return 1
    sleep 0.1
  done
}
