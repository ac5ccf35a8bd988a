# Sourced by sweep.sh and sweep_slurm.sh: the combinations of sweep axes.
# combinations AXIS... sets the array `combos`: every combination of the axes' values, each as
# "key1=v1;key2=v2" (an AXIS is key=v1,v2,...: a dotted config key and comma-separated TOML values).
# An axis without `=` is refused (exit 2).
combinations() {
  combos=("")
  local axis key values next c v vals
  for axis in "$@"; do
    [[ $axis == *=* ]] || { echo "sweep: axis '$axis' is not key=v1,v2,..." >&2; exit 2; }
    key=${axis%%=*} values=${axis#*=}
    next=()
    IFS=, read -ra vals <<< "$values"
    for c in "${combos[@]}"; do for v in "${vals[@]}"; do next+=("${c:+$c;}$key=$v"); done; done
    combos=("${next[@]}")
  done
}
