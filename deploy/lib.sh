# Shared by the deploy scripts.
# alive PID: running and not a zombie (a killed child of a subreaper such as
# ctest stays a zombie until reaped; kill -0 still succeeds on it).
alive() {
  kill -0 "$1" 2>/dev/null || return 1
  local state
  state=$(ps -o stat= -p "$1" 2>/dev/null | tr -d ' ')
  [ -n "$state" ] && [ "${state#Z}" = "$state" ]
}
