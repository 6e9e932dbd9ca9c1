#!/usr/bin/env bash
# Install what SAPIEN needs to render on the CPU: Mesa >= 25 (lavapipe Vulkan driver).
# Debian 13 ships it; Debian 12 needs the bookworm-backports suite. The archive URI is read
# from the machine's own apt sources, never written here. Idempotent and quick when done.
set -euo pipefail

vulkan_ok() {
  # lavapipe from Mesa 22 is listed by the loader but rejected by SAPIEN; ask for >= 25.
  command -v vulkaninfo >/dev/null 2>&1 || return 1
  local ver
  ver=$(vulkaninfo --summary 2>/dev/null | awk -F'Mesa ' '/driverInfo/ {split($2, a, "."); print a[1]; exit}')
  [ -n "${ver:-}" ] && [ "$ver" -ge 25 ]
}

if vulkan_ok; then
  echo "[setup_system] Vulkan with Mesa >= 25 already works."
  exit 0
fi

if [ ! -f /etc/debian_version ]; then
  echo "[setup_system] Not a Debian system: install Mesa >= 25 (lavapipe) and vulkan-tools yourself." >&2
  exit 0
fi
major=$(cut -d. -f1 /etc/debian_version)
sudo_cmd=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
    sudo_cmd="sudo"
  else
    echo "[setup_system] Not root. Run this once as root, then re-run make:" >&2
    echo "  sudo bash scripts/setup_system.sh" >&2
    exit 0
  fi
fi

pkgs="mesa-vulkan-drivers libvulkan1 vulkan-tools"
if [ "$major" = "12" ]; then
  list=/etc/apt/sources.list.d/bookworm-backports.sources
  if [ ! -f "$list" ]; then
    uri=""
    if [ -f /etc/apt/sources.list.d/debian.sources ]; then
      uri=$(awk '/^URIs:/ {print $2; exit}' /etc/apt/sources.list.d/debian.sources)
    fi
    if [ -z "$uri" ] && [ -f /etc/apt/sources.list ]; then
      uri=$(awk '/^deb / && $3 ~ /^bookworm$/ {print $2; exit}' /etc/apt/sources.list)
    fi
    if [ -z "$uri" ]; then
      echo "[setup_system] Could not find a Debian archive URI in the apt sources." >&2
      exit 1
    fi
    printf 'Types: deb\nURIs: %s\nSuites: bookworm-backports\nComponents: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n' "$uri" \
      | $sudo_cmd tee "$list" >/dev/null
  fi
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq -t bookworm-backports $pkgs >/dev/null
else
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq $pkgs >/dev/null
fi

if vulkan_ok; then
  echo "[setup_system] Installed Mesa lavapipe; Vulkan works."
else
  echo "[setup_system] Vulkan still does not report Mesa >= 25; rendering will fail." >&2
  exit 1
fi
