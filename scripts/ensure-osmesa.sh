#!/usr/bin/env bash
# Offscreen MuJoCo rendering on a machine without a GPU needs OSMesa (Debian: libosmesa6).
# With an NVIDIA GPU, EGL is used instead and nothing is needed here.
set -euo pipefail
if command -v nvidia-smi >/dev/null 2>&1 && nvidia-smi >/dev/null 2>&1; then
    echo "ensure-osmesa: NVIDIA GPU found, MuJoCo will render with EGL"
    exit 0
fi
if ldconfig -p 2>/dev/null | grep -q 'libOSMesa\.so'; then
    exit 0
fi
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
    echo "ensure-osmesa: installing libosmesa6 for offscreen rendering"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libosmesa6 >/dev/null
    exit 0
fi
echo "ensure-osmesa: offscreen rendering needs OSMesa. Install it, e.g.: sudo apt-get install libosmesa6" >&2
exit 1
