#!/usr/bin/env bash
# Paste the README's CLI quick-start, line by line and in order, into one shell and check that
# every line succeeds; print each line's wall and CPU time (user + system, children included).
#
#   scripts/readme-check.sh [--passes N] [--keep]
#
# The lines are those of the fenced blocks that follow a `<!-- readme-check -->` line in
# README.md. They run in a fresh temporary folder holding a `.venv` link to the project's venv
# (what `make install` builds; VENV=... picks another), with an empty kernel cache
# (NUMBA_CACHE_DIR), so the first pass shows what a first run costs (kernels compiling) and a
# second pass (--passes 2) what a warm run costs. A `passive3d view` line is started in the
# background, its page fetched once, and the server stopped with SIGTERM (as Ctrl-C would).
set -euo pipefail

REPO="$(cd "$(dirname "$0")/.." && pwd)"
VENV="${VENV:-$REPO/.venv}"
PASSES=1
KEEP=0
while [ $# -gt 0 ]; do
  case "$1" in
    --passes) PASSES="$2"; shift 2 ;;
    --keep) KEEP=1; shift ;;
    *) echo "usage: $0 [--passes N] [--keep]" >&2; exit 2 ;;
  esac
done
if [ ! -x "$VENV/bin/passive3d" ] || [ ! -f "$VENV/bin/activate" ]; then
  echo "readme-check: no passive3d in $VENV (run make install first, or set VENV=...)" >&2
  exit 2
fi

WORK="$(mktemp -d)"
cleanup() { if [ "$KEEP" = 1 ]; then echo "kept $WORK"; else rm -rf "$WORK"; fi; }
trap cleanup EXIT
ln -s "$VENV" "$WORK/.venv"
export NUMBA_CACHE_DIR="$WORK/.kernel-cache"
export MPLBACKEND=Agg

# the quick-start's lines: every fenced block after a <!-- readme-check --> marker
awk '
  /<!-- readme-check -->/ { armed = 1; next }
  armed && /^```/ && !inside { inside = 1; next }
  inside && /^```/ { inside = 0; armed = 0; next }
  inside { print }
' "$REPO/README.md" > "$WORK/lines.txt"
if [ ! -s "$WORK/lines.txt" ]; then
  echo "readme-check: no <!-- readme-check --> block in README.md" >&2
  exit 2
fi

# one shell for all lines (an activation on one line holds for the next), each line timed
{
  echo 'set -u'
  echo 'cd "$READMECHECK_WORK"'
  cat <<'EOF'
__serve() {  # a viewer line: start it, fetch its page, stop it as Ctrl-C would
  "$@" > .view.log 2>&1 &
  local pid=$! url="" i
  for i in $(seq 1 1200); do
    url=$(grep -o 'http://[^ ]*' .view.log | head -n 1 || true)
    [ -n "$url" ] && break
    kill -0 "$pid" 2>/dev/null || break
    sleep 0.1
  done
  if [ -z "$url" ]; then cat .view.log; kill -TERM "$pid" 2>/dev/null; return 1; fi
  .venv/bin/python -c 'import sys, urllib.request; assert urllib.request.urlopen(sys.argv[1], timeout=60).status == 200' "$url" || { kill -TERM "$pid"; return 1; }
  kill -TERM "$pid"; wait "$pid"
}
__run() {  # __run N 'LINE': run LINE, report its wall and CPU time; stop at the first failure
  local rc times
  TIMEFORMAT='%R %U %S'
  { time eval "$2" > ".line$1.log" 2>&1 ; } 2> ".time$1" && rc=0 || rc=$?
  times=$(tail -n 1 ".time$1")
  printf '%7.1f s %7.1f s cpu  %s  %s\n' $(echo "$times" | awk '{ print $1, $2 + $3 }') \
    "$([ $rc = 0 ] && echo ok || echo FAIL)" "$2"
  if [ $rc != 0 ]; then echo "---- output of the failed line:"; tail -n 30 ".line$1.log"; exit 1; fi
}
EOF
  # what `make demo` runs, as the README's quick-start is pasted after it
  printf '__run 0 %q\n' '.venv/bin/passive3d warm && .venv/bin/passive3d demo -o out/demo  # make demo'
  n=0
  while IFS= read -r line; do
    n=$((n + 1))
    stripped="${line#"${line%%[![:space:]]*}"}"
    [ -z "$stripped" ] && continue
    case "$stripped" in \#*) continue ;; esac
    case "$stripped" in passive3d\ view\ *|.venv/bin/passive3d\ view\ *) line="__serve $line" ;; esac
    printf '__run %d %q\n' "$n" "$line"
  done < "$WORK/lines.txt"
} > "$WORK/quickstart.sh"

status=0
for pass in $(seq 1 "$PASSES"); do
  echo "== load average: $(cut -d ' ' -f 1-3 /proc/loadavg), $(nproc) cores"
  if [ "$pass" = 1 ]; then echo "== pass 1 (empty kernel cache: the first run)"; else echo "== pass $pass (warm)"; fi
  t0=$(date +%s)
  READMECHECK_WORK="$WORK" bash "$WORK/quickstart.sh" || { status=1; break; }
  echo "   total $(( $(date +%s) - t0 )) s"
done
[ "$status" = 0 ] && echo "readme-check: every quick-start line passed" || echo "readme-check: FAILED" >&2
exit "$status"
