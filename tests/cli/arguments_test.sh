#!/bin/bash
# Every command reads its arguments through one parser (cli/args.h): the same wording for an
# unknown option, a missing value, a value of the wrong kind and a value out of range, each naming
# the option (and the range and value where there is one), and --help listing the table.
set -u
scenic="$1"
fail() { echo "FAIL: $*"; exit 1; }
# refused COMMAND EXPECTED ARGS...: exits non-zero and says EXPECTED on stderr.
refused() {
  local command="$1" expected="$2"
  shift 2
  local err
  if err=$("$scenic" "$command" "$@" 2>&1 >/dev/null); then fail "$command $* accepted"; fi
  [[ "$err" == *"$expected"* ]] || fail "$command $*: expected '$expected', got '$err'"
}
for command in experiment sweep serve view recon render demo; do
  refused "$command" "unknown option --colour (see scenic $command --help)" --colour red
  "$scenic" "$command" --help > /tmp/arguments_test_help.$$ || fail "$command --help failed"
  grep -q '^  --' /tmp/arguments_test_help.$$ || fail "$command --help lists no options"
done
rm -f /tmp/arguments_test_help.$$
refused serve "--port needs a value" --port
refused experiment "--pairs needs a value" --pairs
refused serve "--port: '1e20' is not an integer" --port 1e20
refused experiment "--pairs: '2.5' is not an integer" --pairs 2.5
refused demo "--scans: 'many' is not a number" --scans many
refused serve "--port: must be in [0, 65535], got 70000" --port 70000
refused serve "--yield-ms: must be in [0, 60000], got -1" --yield-ms -1
refused sweep "--cores: must be in [1, 4096], got 0" --out /tmp/none --config none.json --cores 0
refused view "--size: must be in [64, 8192], got 10" . --size 10x10
refused demo "--rays: must be in [1, 1e+07], got 0" --rays 0
refused experiment "--particles: must be in [10, 100000], got 5" --particles 5
refused experiment "--never-sit: must be on or off, got 'yes'" --never-sit yes
echo PASS
