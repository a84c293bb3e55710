#!/usr/bin/env bash
# lcm-spy with frontel's types. Debian's /usr/bin/lcm-spy passes -Xincgc,
# which Java 17 rejects, so we start lcm.spy.Spy ourselves with lcm.jar,
# jchart2d and every type jar of the build on the class path (lcm-spy finds
# types by scanning the class path).
#
#   scripts/spy.sh [--lcm-url=URL]     (default: the URL in config/system.yaml,
#                                       or LCM_DEFAULT_URL)
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BUILD=${FRONTEL_BUILD_DIR:-$ROOT/build}

url=""
for arg in "$@"; do
  case "$arg" in
    --lcm-url=*) url=${arg#--lcm-url=} ;;
    *) echo "frontel spy: unknown argument '$arg' (use --lcm-url=URL)" >&2; exit 2 ;;
  esac
done
if [ -z "$url" ]; then
  url=$("$BUILD/bin/frontel-bustool" url --config "${FRONTEL_CONFIG:-$ROOT/config/system.yaml}")
fi

cp=/usr/share/java/lcm.jar:/usr/share/java/jchart2d.jar
shopt -s nullglob
jars=("$BUILD"/java/*.jar)
if [ ${#jars[@]} -eq 0 ]; then
  echo "frontel spy: no type jars in $BUILD/java (run ./frontel build with a JDK installed)" >&2
  exit 1
fi
for jar in "${jars[@]}"; do cp="$cp:$jar"; done
for need in /usr/share/java/lcm.jar /usr/share/java/jchart2d.jar; do
  [ -f "$need" ] || { echo "frontel spy: $need missing (run ./frontel setup)" >&2; exit 1; }
done
if [ -z "${DISPLAY:-}" ]; then
  echo "frontel spy: no DISPLAY; lcm-spy is a window (for a headless check: xvfb-run ./frontel spy)" >&2
  exit 1
fi
echo "frontel spy: $url with ${jars[*]}" >&2
exec java -server -Djava.net.preferIPv4Stack=true -Xmx256m -Xms64m -ea -cp "$cp" lcm.spy.Spy --lcm-url="$url"
