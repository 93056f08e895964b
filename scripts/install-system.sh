#!/usr/bin/env bash
# Installs the system part lexibench needs: a Vulkan driver SAPIEN can render with, and
# Debian's chromium (headless) for the HTML report test.
# Without a GPU that is Mesa's software driver (lavapipe), which SAPIEN 3.0.3 accepts
# only from Mesa 24.3 on. Debian 12 ships 22.3, so there it comes from bookworm-backports.
# Idempotent: it checks first and changes nothing when a suitable driver is present.
set -euo pipefail

say() { echo "[install-system] $*"; }

have_lavapipe() {
    # The installed mesa-vulkan-drivers version decides; lavapipe's ICD file must exist.
    local v
    v=$(dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null || true)
    [ -n "$v" ] || return 1
    ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1 || return 1
    dpkg --compare-versions "$v" ge "24.3" || return 1
    say "mesa-vulkan-drivers $v with lavapipe is installed; nothing to do"
}

if ! command -v dpkg-query >/dev/null 2>&1; then
    say "not a Debian-based system: install Mesa >= 24.3 with lavapipe (or a GPU Vulkan driver) yourself"
    exit 0
fi

# Debian's chromium: the headless browser tests/test_html_report.py opens the HTML report in.
install_chromium() {
    if command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1; then
        say "chromium is installed; nothing to do"
        return 0
    fi
    local sudo=""
    if [ "$(id -u)" != "0" ]; then sudo="sudo"; fi
    say "installing chromium (headless, for the HTML report test)"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq chromium >/dev/null
    command -v chromium >/dev/null 2>&1 || { say "chromium still missing after install"; exit 1; }
}

if have_lavapipe; then install_chromium; exit 0; fi

SUDO=""
if [ "$(id -u)" != "0" ]; then SUDO="sudo"; fi

. /etc/os-release
suite_opt=()
if [ "${VERSION_CODENAME:-}" = "bookworm" ]; then
    src=/etc/apt/sources.list.d/debian.sources
    if [ -f "$src" ] && ! grep -q 'bookworm-backports' "$src"; then
        say "adding bookworm-backports to $src (Mesa 25 lives there; bookworm's 22.3 is too old for SAPIEN)"
        $SUDO sed -i -E '0,/^Suites:(.*\bbookworm\b.*)$/s//Suites:\1 bookworm-backports/' "$src"
    elif [ ! -f "$src" ] && ! grep -rqs 'bookworm-backports' /etc/apt/sources.list /etc/apt/sources.list.d/; then
        say "adding /etc/apt/sources.list.d/backports.list"
        echo "deb http://deb.debian.org/debian bookworm-backports main" | $SUDO tee /etc/apt/sources.list.d/backports.list >/dev/null
    fi
    suite_opt=(-t bookworm-backports)
fi

say "apt-get update"
$SUDO apt-get update -qq
say "installing mesa-vulkan-drivers and libvulkan1 ${suite_opt[*]:-}"
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${suite_opt[@]}" mesa-vulkan-drivers libvulkan1 >/dev/null
have_lavapipe || { say "lavapipe still missing or too old after install"; exit 1; }
install_chromium
