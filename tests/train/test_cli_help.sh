#!/usr/bin/env bash
# Every option each dfm command accepts is in its --help and in dfm --help, and only those:
# the option names are read from the commands' option tables in train/cmd_<name>.c (the
# source, not the program's own listing), each is then given to the program, which must not
# call it unknown. Unknown options, abbreviations and bad values end with exit 2 and a message
# naming the option; --help exits 0.
set -uo pipefail
DFM=${DFM_BIN:?DFM_BIN must point at the dfm program}
SRC=${DFM_SOURCE_DIR:?DFM_SOURCE_DIR must point at the source tree}
T=$(mktemp -d /tmp/dfm_cli_help.XXXXXX)
trap 'rm -rf "$T"' EXIT
fails=0
fail() { echo "FAIL: $*"; fails=$((fails+1)); }

commands=$(sed -n 's/^ *{"\([a-z-]*\)", cmd_[a-z_]*,.*/\1/p' "$SRC/train/main.c")
[ "$(echo "$commands" | wc -w)" -ge 8 ] || fail "found only '$commands' in train/main.c's command table"
"$DFM" --help > "$T/all" 2>&1 || fail "dfm --help exits $?"
for c in $commands; do
  file="$SRC/train/cmd_${c//-/_}.c"
  [ -f "$file" ] || { fail "no $file"; continue; }
  # Table rows: {"name", 'x' or 0, CLI_KIND, ...
  opts=$(sed -n 's/^ *{"\([a-z0-9-]*\)", \(0\|'"'"'.'"'"'\), CLI_[A-Z0-9]*,.*/\1/p' "$file")
  [ -n "$opts" ] || { fail "$c: no option table in $file"; continue; }
  "$DFM" "$c" --help > "$T/help" 2> "$T/err" || fail "dfm $c --help exits $?"
  [ -s "$T/err" ] && fail "dfm $c --help wrote to stderr: $(head -1 "$T/err")"
  grep -q "^usage: dfm $c " "$T/help" || fail "dfm $c --help has no usage line"
  # The brief listing of this command in dfm --help: from its line to the next blank line.
  awk -v c="$c" '$1 == c {on = 1} on && /^$/ {exit} on' "$T/all" > "$T/brief"
  n=0
  for o in $opts; do
    n=$((n+1))
    grep -qE -- "^  (-., )?--$o( |$)" "$T/help" || fail "dfm $c --help does not list --$o"
    grep -qE -- "(^| )--$o( [A-Z]|,|$)" "$T/brief" || fail "dfm --help does not list --$o under $c"
    # Accepted: whatever else goes wrong, the option itself is known.
    timeout 60 "$DFM" "$c" "--$o" > /dev/null 2> "$T/err" < /dev/null
    grep -q "unknown option" "$T/err" && fail "dfm $c refuses its own option --$o: $(head -1 "$T/err")"
  done
  # Nothing listed that the table lacks (the generated help has one row per table entry + --help).
  listed=$(grep -cE '^  (-., )?--[a-z]' "$T/help")
  [ "$listed" -eq $((n + 1)) ] || fail "dfm $c --help lists $listed options, the table has $n (+ --help)"
  # Unknown options and abbreviations: exit 2 and the option named.
  "$DFM" "$c" --frobnicate > /dev/null 2> "$T/err"; rc=$?
  [ $rc -eq 2 ] && grep -q "dfm $c: unknown option '--frobnicate'" "$T/err" || fail "dfm $c --frobnicate: exit $rc, $(head -1 "$T/err")"
  first=$(echo "$opts" | head -1)
  if [ ${#first} -gt 2 ]; then
    "$DFM" "$c" "--${first:0:2}" x > /dev/null 2> "$T/err"; rc=$?
    [ $rc -eq 2 ] && grep -q "unknown option '--${first:0:2}'" "$T/err" || fail "dfm $c --${first:0:2} (abbreviation): exit $rc, $(head -1 "$T/err")"
  fi
  echo "ok: dfm $c: $n options in --help and dfm --help, all accepted"
done

# Bad values: exit 2, the option and the allowed values named.
bad() {  # pattern, args...
  local pat=$1; shift
  "$DFM" "$@" > /dev/null 2> "$T/err"; local rc=$?
  if [ $rc -eq 2 ] && grep -qF -- "$pat" "$T/err"; then echo "ok: dfm $* -> 2: $(head -1 "$T/err")"
  else fail "dfm $* -> $rc (want 2, '$pat'): $(head -1 "$T/err")"; fi
}
bad "--zoomout '9': expected K0:K1 with 2 <= K0 <= K1 <= 1024" eval ckpt --zoomout 9
bad "--zoomout '80:35': expected K0:K1 with 2 <= K0 <= K1 <= 1024" match a b --zoomout 80:35 --out m
bad "--zoomout '2:2000': expected K0:K1 with 2 <= K0 <= K1 <= 1024" match a b --zoomout 2:2000 --out m
bad "--k needs an integer in [2, 300] (got '1e3')" match a b --k 1e3 --out m
bad "--k needs an integer in [1, 100000] (got '99999999999999999999')" precompute a.off --k 99999999999999999999
bad "--orient needs a number >= 0 (got 'nan')" match a b --orient nan --out m
bad "--seed needs a non-negative integer (got '-1')" demo-data d --seed -1
bad "--shapes needs an integer in [2, 100000] (got '1x')" demo-data d --shapes 1x
bad "--seed needs a non-negative integer (got '12abc')" perturb d --out o --seed 12abc
bad "--render-width needs a width in pixels, 800..8000 (got '799')" eval ckpt --render-width 799
bad "--set needs section.key=value" train cfg.yaml --set
bad "--values needs a path" transfer a b --values
bad "too many arguments ('c'): expected SRC TGT" match a b c --out m
"$DFM" > /dev/null 2>&1; rc=$?
[ $rc -eq 2 ] || fail "dfm without a command exits $rc, not 2"
"$DFM" frobnicate > /dev/null 2> "$T/err"; rc=$?
[ $rc -eq 2 ] && grep -q "unknown command 'frobnicate'" "$T/err" || fail "dfm frobnicate: exit $rc"
echo "cli help: $fails failure(s)"
[ "$fails" -eq 0 ]
