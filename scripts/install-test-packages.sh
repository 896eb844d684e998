#!/usr/bin/env bash
# The Debian packages the viewer's window tests need: Mesa's software Vulkan
# (lavapipe) for wgpu, Xvfb for a real X display, xdotool for clicks,
# ImageMagick for screenshots, and the X11/xkbcommon libraries winit loads
# at run time. Without them `cargo test --workspace` still passes (those
# tests say they were skipped); CI installs them and requires the tests.
# Slurm and munge for scripts/slurm-smoke.sh (a private single-node cluster
# that CI starts after the tests).
set -euo pipefail
SUDO=""
if [ "$(id -u)" != 0 ] && command -v sudo >/dev/null; then SUDO=sudo; fi
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends \
    mesa-vulkan-drivers libvulkan1 xvfb xauth xdotool imagemagick \
    libx11-6 libx11-xcb1 libxcursor1 libxrandr2 libxi6 libxkbcommon0 libxkbcommon-x11-0 \
    slurm-wlm munge \
    >/dev/null
