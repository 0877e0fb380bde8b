# Shared by the deploy scripts.
# alive PID: running and not a zombie (a killed child of a subreaper such as
# ctest stays a zombie until reaped; kill -0 still succeeds on it).
alive() {
  kill -0 "$1" 2>/dev/null || return 1
  local state
  state=$(ps -o stat= -p "$1" 2>/dev/null | tr -d ' ')
  [ -n "$state" ] && [ "${state#Z}" = "$state" ]
}
# profile_key FILE SECTION.KEY: a value of a dumped profile (quadsim
# --dump-profile: two spaces per level, one key per line), quotes removed;
# empty when absent. e.g. profile_key RUN/profile.yaml runtime.security.dir
profile_key() {
  awk -v path="$2" 'BEGIN { n = split(path, part, "."); depth = 1 }
    /^ *(#|$)/ { next }
    { match($0, /^ */); level = RLENGTH / 2; key = $1; sub(/:$/, "", key)
      if (level < depth - 1) exit  # left the section that held the path so far
      if (level == depth - 1 && key == part[depth]) {
        if (depth == n) { value = $0; sub(/^[^:]*:[ ]*/, "", value); gsub(/"/, "", value); print value; exit }
        depth++
      } }' "$1"
}
# clean_shm_files MARKER: remove Fast DDS shared-memory files created after
# MARKER (a file) that no live process maps any more: data-sharing segments
# (fast_datasharing_*) and SHM transport ports (fastrtps_port*, their
# sem.*_mutex). Fast DDS 2.9 leaves them behind when a process is killed or
# dies, and `fastdds shm clean` does not see these (it reports 0 zombies).
clean_shm_files() {
  local marker="$1" f mapped
  [ -e "$marker" ] || return 0
  mapped=$(cat /proc/[0-9]*/maps 2>/dev/null | grep -o '/dev/shm/[^ ]*' | sort -u || true)
  for f in /dev/shm/fast_datasharing_* /dev/shm/fastrtps_* /dev/shm/sem.fastrtps_*; do
    [ -f "$f" ] && [ "$f" -nt "$marker" ] || continue
    printf '%s\n' "$mapped" | grep -qxF "$f" || rm -f "$f"
  done
}
