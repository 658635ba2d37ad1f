#!/usr/bin/env bash
# Installs the posefair Python package for Debian's python3 (and posefair-server and posefair,
# which posefair.local() and the Blender add-on start, and the add-on's zip in
# share/posefair/), after scripts/setup.sh has installed what is missing and built.
# PREFIX defaults to /usr/local: the package lands in /usr/local/lib/python3.11/dist-packages.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
SUDO=""
if [ "$(id -u)" -ne 0 ] && [ -z "${PREFIX:-}" ]; then SUDO="sudo"; fi
$SUDO cmake --install "${BUILD_DIR:-build}" --prefix "${PREFIX:-/usr/local}"
echo "install-python: try it with: /usr/bin/python3 -c 'import posefair; help(posefair)'" >&2
