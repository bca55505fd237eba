#!/usr/bin/env bash
# Installs what the renderer and its tests need on Debian or Ubuntu, if it is missing:
# the Vulkan loader, Mesa's lavapipe (a software Vulkan driver, so no GPU is needed),
# the validation layers, shaderc/glslang/SPIRV-Tools to compile the shaders, and RenderDoc's
# library and Python module for --renderdoc-capture and tests/renderdoc.rs (no Qt GUI),
# and for `caustics view` the X11 libraries winit loads at run time, with Xvfb, the
# virtual X server tests/view.rs opens its windows on; g++ builds NVIDIA's FLIP (C++),
# which `caustics accuracy` links through the nv-flip crate.
set -euo pipefail

PACKAGES=(
  libvulkan1 mesa-vulkan-drivers vulkan-validationlayers vulkan-tools
  libshaderc-dev glslang-dev spirv-tools g++
  librenderdoc python3-renderdoc
  xvfb libx11-6 libx11-xcb1 libxcursor1 libxi6 libxkbcommon-x11-0
)

if ! command -v apt-get >/dev/null 2>&1 || ! command -v dpkg >/dev/null 2>&1; then
  echo "tools/setup.sh installs packages with apt-get (Debian/Ubuntu). On this system, install:" >&2
  echo "  the Vulkan loader, a Vulkan driver (Mesa's lavapipe works without a GPU)," >&2
  echo "  the Khronos validation layers, and the static libraries of shaderc" >&2
  echo "  (libshaderc_combined.a), glslang and SPIRV-Tools; set SHADERC_LIB_DIR to their folder." >&2
  exit 1
fi

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "installing: ${missing[*]}" >&2
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

if ! command -v cargo >/dev/null 2>&1; then
  echo "cargo not found: install Rust (https://rustup.rs, or apt-get install cargo on Debian 13+)" >&2
  exit 1
fi
