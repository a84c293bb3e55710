#!/usr/bin/env bash
# Fails when scripts/setup.sh falls behind what the build and the tests use.
#
#   test/setup/setup_closure_test.sh SOURCE_DIR BUILD_DIR
#
# A fresh Debian 12 machine has its base system (packages of Priority
# "required", and the Essential ones) and what setup.sh installs: its list and
# that list's Depends closure (apt-cache depends --recurse without
# Recommends, as setup.sh installs with --no-install-recommends). Every system
# file the configured build uses must belong to a package there:
#   - libraries on the link lines (link.txt; -lNAME resolved as the linker does),
#   - files and folders the CMake cache found (FILEPATH and PATH entries),
#   - headers the compiler read (the .o.d dependency files of what was built),
#   - every program the tests and scripts run (PROGRAMS below).
# A file owned by a package outside that set, or by no package at all (a
# library a CMake config names but nothing installed), is reported with its
# owner, and the test fails. A machine where someone installed the missing
# package by hand therefore still fails here.
set -euo pipefail

source_dir=${1:?usage: setup_closure_test.sh SOURCE_DIR BUILD_DIR}
build_dir=${2:?usage: setup_closure_test.sh SOURCE_DIR BUILD_DIR}

# What the tests, the demo, the benchmarks and scripts/ run besides the build
# tools the cache names (clang++: scripts/fuzz.sh's build). Keep in step with
# the scripts.
PROGRAMS=(
  bash c++ make cmake ctest pkg-config ccache git
  clang++ clang
  lcm-logger lcm-logplayer java javac jar
  ip nft unshare setsid timeout pgrep jq
  Xvfb xvfb-run xwininfo xwd convert compare
  awk sed grep
  node npm chromium env
)

fail() { echo "setup-closure: $*" >&2; exit 1; }
command -v dpkg-query >/dev/null && command -v apt-cache >/dev/null || fail "needs dpkg-query and apt-cache (Debian)"
[ -f "$build_dir/CMakeCache.txt" ] || fail "$build_dir is not a configured build (no CMakeCache.txt)"

mapfile -t listed < <(bash "$source_dir/scripts/setup.sh" --list)
[ ${#listed[@]} -gt 0 ] || fail "scripts/setup.sh --list printed no package"

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# The packages a fresh machine has after setup.sh: base system + closure.
{
  dpkg-query -W -f='${Package} ${Priority} ${Essential}\n' | awk '$2 == "required" || $3 == "yes" { print $1 }'
  apt-cache depends --recurse --no-recommends --no-suggests --no-conflicts --no-breaks --no-replaces \
    --no-enhances "${listed[@]}" | awk '!/^ / { gsub(/[<>]/, ""); print }'
} | sed 's/:.*//' | sort -u >"$work/allowed"
for p in "${listed[@]}"; do
  grep -qx "$p" "$work/allowed" || fail "apt-cache knows no package '$p' from setup.sh's list (run apt-get update?)"
done

# The files the build uses, one absolute path a line.
{
  find "$build_dir" -name link.txt -print0 | xargs -0 cat | tr ' ' '\n' | while read -r token; do
    case "$token" in
      -l*)  # the linker takes libNAME.so, else libNAME.a
        library=$(c++ -print-file-name="lib${token#-l}.so")
        [[ $library == /* ]] || library=$(c++ -print-file-name="lib${token#-l}.a")
        [[ $library == /* ]] && echo "$library" || echo "/MISSING/library lib${token#-l}.so (for $token)"
        ;;
      /*) echo "$token" ;;
    esac
  done
  sed -n 's/^[A-Za-z0-9_.+-]*:\(FILEPATH\|PATH\)=\(\/.*\)$/\2/p' "$build_dir/CMakeCache.txt" | tr ';' '\n'
  find "$build_dir" -name '*.o.d' -print0 | xargs -0 -r cat | tr ' \\' '\n\n' | sed -n 's/:$//; /^\//p'
  # Where a fresh machine has them (not /usr/local: nothing of Debian's is there).
  for program in "${PROGRAMS[@]}"; do
    path=$(PATH=/usr/sbin:/usr/bin:/sbin:/bin command -v "$program" || true)
    echo "${path:-/MISSING/program $program}"
  done
} | grep -E '^/(usr|lib|bin|sbin|etc|opt|MISSING)/' |
  grep -vE "^($(realpath "$source_dir")|$(realpath "$build_dir"))/" | sort -u >"$work/used"
[ -s "$work/used" ] || fail "found no file the build uses under $build_dir (not built yet?)"

# Each path cleaned of ../ (symlinks kept: libfoo.so belongs to the -dev
# package, its target to the runtime one) beside what it resolves to.
xargs -d '\n' realpath -s -m -- <"$work/used" >"$work/lexical"
xargs -d '\n' readlink -m -- <"$work/used" | paste "$work/used" "$work/lexical" - >"$work/resolved"

# One awk pass: owners from dpkg's file lists; each path looked up as
# written (and through usrmerge's /lib = /usr/lib), and only when no package
# owns it as written, as it resolves (/usr/bin/java through
# /etc/alternatives). A path passes when one of its owners is in the allowed
# set (folders are often shared by several).
problems=$(
  awk -F'\t' '
    function merged(p) {
      if (p ~ /^\/usr\/(lib|bin|sbin)\//) return substr(p, 5)
      if (p ~ /^\/(lib|bin|sbin)\//) return "/usr" p
      return p
    }
    FILENAME == ARGV[1] { allowed[$1] = 1; next }
    FILENAME == ARGV[2] {
      used[++n] = $1
      cand[n, 1] = $2; cand[n, 2] = merged($2); cand[n, 3] = $3; cand[n, 4] = merged($3)
      for (k = 1; k <= 4; ++k) want[cand[n, k]] = 1
      next
    }
    {
      if (!($1 in want)) next
      pkg = FILENAME; sub(/.*\//, "", pkg); sub(/\.list$/, "", pkg); sub(/:.*/, "", pkg)
      owners[$1] = owners[$1] " " pkg
    }
    END {
      for (i = 1; i <= n; ++i) {
        path = cand[i, 1]
        if (path ~ /^\/MISSING\//) {
          print "MISSING  " substr(path, 10) ": no installed package provides it"; bad++; continue
        }
        all = owners[cand[i, 1]] (cand[i, 2] != cand[i, 1] ? owners[cand[i, 2]] : "")
        if (all == "") all = owners[cand[i, 3]] (cand[i, 4] != cand[i, 3] ? owners[cand[i, 4]] : "")
        if (all == "") {
          if (system("test -d \"" path "\"") == 0) continue  # a folder made at install time (/usr/local)
          if (system("test -e \"" path "\"") == 0) print "UNOWNED  " path ": exists, but no package owns it (installed by hand?)"
          else print "MISSING  " path ": the build uses it, but no installed package provides it"
          bad++; continue
        }
        ok = 0; m = split(all, list, " ")
        for (j = 1; j <= m; ++j) if (list[j] in allowed) ok = 1
        if (!ok) { print "OUTSIDE  " path ": owned by" all ", which scripts/setup.sh does not install"; bad++ }
      }
      print bad + 0 > "/dev/stderr"
    }' "$work/allowed" "$work/resolved" /var/lib/dpkg/info/*.list 2>&1 >"$work/report"
)
cat "$work/report"
echo "setup-closure: $(wc -l <"$work/used") files and programs checked against ${#listed[@]} listed packages" \
  "($(wc -l <"$work/allowed") with their Depends and the base system)"
if [ "$problems" != 0 ]; then
  echo "setup-closure: $problems outside what scripts/setup.sh installs: add the packages to its list" >&2
  exit 1
fi
echo "setup-closure: every file the build uses comes from scripts/setup.sh's packages"
