# Shared by the deploy scripts.
# The recorder is not in the control loop: its threads (6 kHz of raw
# samples, compression) run below the loop's priority so that they never
# delay it on a shared CPU (docs/realtime.md#scheduling).
recorder_priorities=(runtime.rt_priority=40 runtime.dds_priority=30)
# add_recorder_priorities ARRAY FLAG: appends FLAG KEY=VALUE per priority to ARRAY
# (FLAG --set; quad-vehicle's --record-set).
add_recorder_priorities() {
  local -n into="$1"
  local kv
  for kv in "${recorder_priorities[@]}"; do into+=("$2" "$kv"); done
}
# alive PID: running and not a zombie (a killed child of a subreaper such as
# ctest stays a zombie until reaped; kill -0 still succeeds on it).
# Builtins only, as every helper below that a script calls while a stack
# flies: this kernel runs without kernel preemption ("Dynamic Preempt: none"),
# so a new process's fork and exec hold every real-time thread of their CPU
# until they return (traced up to 1.5 ms; docs/realtime.md#scheduling).
alive() {
  kill -0 "$1" 2>/dev/null || return 1
  local stat
  { read -r stat < "/proc/$1/stat"; } 2>/dev/null || return 1
  stat=${stat##*) }  # the fields after the command name (which may hold spaces)
  [ "${stat%% *}" != Z ] && [ "${stat%% *}" != X ]
}
# parse_options HELP_LINES SPEC "$@": the scripts' option loop. SPEC lists
# the long options: "name" (--name VALUE sets $name, a - in it is _), "name!"
# (a flag: --name sets $name=1), "name+" (repeatable: --name VALUE appends to
# the array $name). -h/--help prints lines HELP_LINES (e.g. 2,8) of the script
# and exits 0; an unknown option or a missing value: exit 2 naming it.
parse_options() {
  local help=$1 spec=" $2 " name var; shift 2
  while [ $# -gt 0 ]; do
    case "$1" in -h|--help) sed -n "${help}p" "$0"; exit 0 ;; esac
    name=${1#--} var=${1#--}; var=${var//-/_}
    if [[ $1 == --?* && $spec == *" $name! "* ]]; then
      printf -v "$var" 1; shift
    elif [[ $1 == --?* && ( $spec == *" $name "* || $spec == *" $name+ "* ) ]]; then
      [ $# -ge 2 ] || { echo "${0##*/}: $1 expects a value" >&2; exit 2; }
      if [[ $spec == *" $name+ "* ]]; then eval "$var+=(\"\$2\")"; else printf -v "$var" '%s' "$2"; fi
      shift 2
    else
      echo "${0##*/}: unknown option '$1' (see --help)" >&2; exit 2
    fi
  done
}
# pause SECONDS: sleep(1) without a new process (a read's timeout on a pipe
# that this shell holds both ends of).
pause() {
  [ -n "${pause_fd:-}" ] || exec {pause_fd}<> <(:)
  read -r -t "$1" -u "$pause_fd" _ || true
}
# tail_follow FD PATTERN: reads what FD (a log open for reading) gained since
# the last call; tail_line = the last whole line containing PATTERN
# (unchanged when none came). A line still being written waits for its end
# (in tail_partial: one log followed at a time).
tail_follow() {
  local line
  while IFS= read -r -u "$1" line; do
    line="${tail_partial:-}$line"; tail_partial=""
    [[ $line == *"$2"* ]] && tail_line=$line
  done
  tail_partial="${tail_partial:-}$line"
}
# status_sim_ms LINE: REPLY = the sim time of a recorder status line
# ("... sim  12.34 s | ...") in whole ms; fails when the line has none.
status_sim_ms() {
  local sim=${1#*sim }
  [ "$sim" != "$1" ] || return 1
  sim=${sim#"${sim%%[! ]*}"}; sim=${sim%% *}
  [[ $sim =~ ^[0-9]+(\.[0-9]+)?$ ]] || return 1
  ms_of "$sim"
}
# now_us: REPLY = CLOCK_REALTIME in whole us ($EPOCHREALTIME, whatever the
# locale's decimal mark).
now_us() { REPLY=${EPOCHREALTIME/[.,]/}; }
# ms_of VALUE: REPLY = a decimal number of seconds (e.g. 12.345) in whole ms.
ms_of() {
  local whole=${1%%.*} frac=${1#*.}
  [ "$frac" = "$1" ] && frac=""
  frac="${frac}000"; frac=${frac:0:3}
  REPLY=$(( 10#${whole:-0} * 1000 + 10#$frac ))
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
