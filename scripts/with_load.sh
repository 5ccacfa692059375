# Sourced by the study scripts (not run alone): a command run with the machine's load average
# (uptime) logged before and after it, so that the times in its output can be read against the
# load they were measured under, and the same for repeated runs.
#   with_load FILE COMMAND...            one run; FILE holds the load, the output, the load
#   repeat_with_load N FILE COMMAND...   N runs; FILE holds the load before each and after the last
with_load() {
  local file=$1
  shift
  { uptime; "$@"; uptime; } > "$file"
}

repeat_with_load() {
  local repeats=$1 file=$2
  shift 2
  : > "$file"
  for _ in $(seq "$repeats"); do
    uptime >> "$file"
    "$@" >> "$file"
  done
  uptime >> "$file"
}
