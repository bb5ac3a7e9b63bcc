#!/usr/bin/env bash
# Reproducible build of LIGGGHTS 3.8.0 (Debian 12 source) + the ftmodes cohesion model(s).
#
#   envs/liggghts/build.sh                 build (or reuse the cached build), print a summary on stderr
#   envs/liggghts/build.sh --print-path    print ONLY the absolute binary path on stdout (builds if needed)
#   envs/liggghts/build.sh --print-path --no-build   exit 1 if not cached (never builds)
#   envs/liggghts/build.sh --tarball PATH  use a local liggghts_3.8.0+repack1.orig.tar.xz (or env LIGGGHTS_TARBALL)
#   envs/liggghts/build.sh --mpi           build against Debian's OpenMPI (mpic++) instead of the MPI STUBS
#
# Cache: ${FTMODES_CACHE:-$HOME/.cache/ftmodes}/liggghts-<key>/bin/liggghts, key = hash of the tarball's
# SHA-256 + build.sh + patches/* + models/* + flavour. See envs/liggghts/README.md.
set -euo pipefail

# All chatter goes to stderr; fd 3 is the real stdout (only --print-path writes there).
exec 3>&1 1>&2

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
TARBALL_NAME="liggghts_3.8.0+repack1.orig.tar.xz"
TARBALL_SHA256="c18721d9a870c5170f03b91e4f1ffe13335c66ed1f0ff2c64ebd3be91c37867a"
SRC_DIRNAME="LIGGGHTS-PUBLIC-3.8.0"
JOBS="${FTMODES_BUILD_JOBS:-2}"

print_path=0
no_build=0
flavour=serial
tarball="${LIGGGHTS_TARBALL:-}"

die() { echo "build.sh: ERROR: $*" >&2; exit 1; }
say() { echo "[liggghts-build] $*" >&2; }

while [ $# -gt 0 ]; do
    case "$1" in
        --print-path) print_path=1 ;;
        --no-build)   no_build=1 ;;
        --mpi)        flavour=mpi ;;
        --tarball)    [ $# -ge 2 ] || die "--tarball needs a PATH"; tarball="$2"; shift ;;
        --tarball=*)  tarball="${1#--tarball=}" ;;
        -h|--help)    sed -n '2,12p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *)            die "unknown option '$1' (see --help)" ;;
    esac
    shift
done

CACHE_ROOT="${FTMODES_CACHE:-$HOME/.cache/ftmodes}"

sha256_of() { sha256sum "$1" | cut -d' ' -f1; }

# ---- cache key: everything under envs/liggghts/ that changes the binary ---------------------------
build_key() {
    {
        echo "tarball $TARBALL_SHA256"
        echo "flavour $flavour"
        (cd "$HERE" && find build.sh patches models -type f 2>/dev/null | LC_ALL=C sort | while read -r f; do
            echo "$f $(sha256_of "$f")"; done)
    } | sha256sum | cut -c1-16
}
KEY="$(build_key)"
PREFIX="$CACHE_ROOT/liggghts-$KEY"
BINARY="$PREFIX/bin/liggghts"

verify_tarball() {   # $1 = path; dies with both sums on mismatch
    [ -f "$1" ] || die "tarball '$1' does not exist"
    local got; got="$(sha256_of "$1")"
    if [ "$got" != "$TARBALL_SHA256" ]; then
        die "checksum mismatch for $1
    expected SHA-256: $TARBALL_SHA256
    actual   SHA-256: $got
  (not the Debian 12 liggghts 3.8.0+repack1 orig tarball; delete it or pass the right one with --tarball)"
    fi
}

# An explicitly given tarball is always checked, even when the build is cached: a wrong file is an error.
if [ -n "$tarball" ]; then
    tarball="$(cd "$(dirname "$tarball")" && pwd)/$(basename "$tarball")" 2>/dev/null || die "tarball '$tarball' does not exist"
    verify_tarball "$tarball"
fi

finish() {
    if [ "$print_path" = 1 ]; then echo "$BINARY" >&3; else say "binary: $BINARY"; fi
    exit 0
}

if [ -x "$BINARY" ]; then finish; fi
if [ "$no_build" = 1 ]; then
    die "no cached LIGGGHTS build ($BINARY missing); run envs/liggghts/build.sh (or make liggghts)"
fi

mkdir -p "$CACHE_ROOT/downloads" "$CACHE_ROOT/logs"

# ---- only one build per key at a time (Snakemake/Make may call us concurrently) ---------------------
if command -v flock >/dev/null 2>&1; then
    exec 9>"$CACHE_ROOT/liggghts-$KEY.lock"
    flock 9
    if [ -x "$BINARY" ]; then finish; fi   # someone else finished it while we waited
fi

# ---- obtain the source tarball -----------------------------------------------------------------------
have_deb_src() {
    grep -hqsE '^[[:space:]]*Types:.*deb-src' /etc/apt/sources.list.d/*.sources 2>/dev/null && return 0
    grep -hqsE '^[[:space:]]*deb-src[[:space:]]' /etc/apt/sources.list /etc/apt/sources.list.d/*.list 2>/dev/null
}

fetch_from_debian() {   # $1 = destination file
    command -v apt-get >/dev/null 2>&1 || die "cannot obtain the LIGGGHTS source: no --tarball / LIGGGHTS_TARBALL given and apt-get is not available"
    if ! have_deb_src; then
        if [ "$(id -u)" != 0 ]; then
            die "cannot obtain the LIGGGHTS source: apt has no deb-src entry and we are not root.
  Add 'Types: deb deb-src' to /etc/apt/sources.list.d/debian.sources (then apt-get update), or pass --tarball PATH"
        fi
        # Fresh machine: add a Debian 12 source-package entry (this file only), then refresh the index.
        say "adding deb-src entry /etc/apt/sources.list.d/ftmodes-deb-src.sources (Debian bookworm main)"
        cat > /etc/apt/sources.list.d/ftmodes-deb-src.sources <<'EOF'
Types: deb-src
URIs: http://deb.debian.org/debian
Suites: bookworm
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
EOF
        apt-get update >&2 || die "cannot obtain the LIGGGHTS source: apt-get update failed"
    fi
    local uris url
    uris="$(cd /tmp && apt-get source --print-uris liggghts 2>/dev/null || true)"
    if ! grep -q "$TARBALL_NAME" <<<"$uris"; then
        if [ "$(id -u)" = 0 ]; then
            say "source index has no liggghts entry; running apt-get update"
            apt-get update >&2 || true
            uris="$(cd /tmp && apt-get source --print-uris liggghts 2>/dev/null || true)"
        fi
    fi
    url="$(grep "$TARBALL_NAME" <<<"$uris" | head -1 | cut -d"'" -f2)"
    [ -n "$url" ] || die "cannot obtain the LIGGGHTS source: 'apt-get source --print-uris liggghts' lists no $TARBALL_NAME (pass --tarball PATH)"
    # Only the orig tarball: the Debian patch tarball of this version 404s, and we use our own patches.
    say "downloading $url"
    curl -fsSL --retry 3 -o "$1.part" "$url" || die "cannot obtain the LIGGGHTS source: download of $url failed (pass --tarball PATH)"
    mv -f "$1.part" "$1"
}

if [ -z "$tarball" ]; then
    tarball="$CACHE_ROOT/downloads/$TARBALL_NAME"
    if [ ! -f "$tarball" ]; then fetch_from_debian "$tarball"; fi
    verify_tarball "$tarball"
fi

# ---- build in a temp dir inside the cache (same filesystem => atomic rename into place) --------------
LOG="$CACHE_ROOT/logs/liggghts-$KEY-$(date +%Y%m%d-%H%M%S).log"
WORK="$(mktemp -d "$CACHE_ROOT/.build-$KEY-XXXXXX")"
trap 'rm -rf "$WORK"' EXIT
say "building LIGGGHTS ($flavour, key $KEY) in $WORK; log $LOG"
start=$(date +%s)

compile_failed() {
    echo "build.sh: ERROR: $1; full log: $LOG" >&2
    echo "---- last lines of the log ----" >&2
    tail -n 40 "$LOG" >&2
    exit 1
}

{
    echo "== ftmodes LIGGGHTS build $(date -u +%FT%TZ) key=$KEY flavour=$flavour"
    echo "== tarball $tarball"
    g++ --version | head -1
} >"$LOG"

tar -xJf "$tarball" -C "$WORK" >>"$LOG" 2>&1 || compile_failed "unpacking $tarball failed"
SRC="$WORK/$SRC_DIRNAME"
[ -d "$SRC/src" ] || compile_failed "tarball does not contain $SRC_DIRNAME/src"

for p in "$HERE"/patches/*.patch; do
    [ -e "$p" ] || continue
    echo "== patch $(basename "$p")" >>"$LOG"
    patch -p1 --forward --batch -d "$SRC" <"$p" >>"$LOG" 2>&1 || compile_failed "patch $(basename "$p") does not apply"
done

# Our model headers must be in src/ before Make.sh generates style_*.h (it greps COHESION_MODEL( etc.).
for m in "$HERE"/models/*; do
    [ -f "$m" ] || continue
    echo "== model $(basename "$m")" >>"$LOG"
    cp "$m" "$SRC/src/"
done

cd "$SRC/src"
if [ "$flavour" = serial ]; then
    (make stubs && make -j"$JOBS" serial) >>"$LOG" 2>&1 || compile_failed "compiling LIGGGHTS (serial, MPI STUBS) failed"
    built="$SRC/src/lmp_serial"
else
    command -v mpic++ >/dev/null 2>&1 || compile_failed "--mpi needs mpic++ (apt-get install libopenmpi-dev openmpi-bin)"
    # The stock Makefile.mpi links VTK 6.2 (not in Debian 12) and adds -funroll-loops: build instead with the
    # serial makefile's flags and OpenMPI's compiler wrapper, so both flavours compile the same code the same way.
    sed -e 's/^CC =.*/CC =\t\tmpic++/' -e 's/^LINK =.*/LINK =\t\tmpic++/' \
        -e 's/^MPI_INC =.*/MPI_INC =/' -e 's/^MPI_PATH =.*/MPI_PATH =/' -e 's/^MPI_LIB =.*/MPI_LIB =/' \
        -e '1s/.*/# ftmodes_mpi = mpic++ with the serial flags, no VTK (written by ftmodes build.sh)/' \
        MAKE/Makefile.serial >MAKE/Makefile.ftmodes_mpi
    make -j"$JOBS" ftmodes_mpi >>"$LOG" 2>&1 || compile_failed "compiling LIGGGHTS (OpenMPI) failed"
    built="$SRC/src/lmp_ftmodes_mpi"
fi
[ -x "$built" ] || compile_failed "make finished but $built is missing"

OUT="$WORK/out"
mkdir -p "$OUT/bin"
cp "$built" "$OUT/bin/liggghts"
{
    echo "key=$KEY"
    echo "flavour=$flavour"
    echo "tarball_sha256=$TARBALL_SHA256"
    echo "built=$(date -u +%FT%TZ)"
    echo "seconds=$(( $(date +%s) - start ))"
    echo "compiler=$(g++ --version | head -1)"
    (cd "$HERE" && find build.sh patches models -type f 2>/dev/null | LC_ALL=C sort | while read -r f; do
        echo "input $f $(sha256_of "$f")"; done)
} >"$OUT/BUILD_INFO"
cp "$LOG" "$OUT/build.log"
if [ "${FTMODES_KEEP_BUILD_TREE:-0}" = 1 ]; then mv "$SRC" "$OUT/build-tree"; fi   # for model development

# Atomic publish: the cache dir appears complete or not at all.
cd "$CACHE_ROOT"
if ! mv -T "$OUT" "$PREFIX" 2>/dev/null; then
    [ -x "$BINARY" ] || compile_failed "could not move the build into $PREFIX"
fi
say "built in $(( $(date +%s) - start )) s"
finish
