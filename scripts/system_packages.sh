#!/usr/bin/env bash
# The Debian packages some tests drive (they skip, saying why, where these are absent):
#   chromium, chromium-driver  the browser test of `cra view` (tests/view/test_browser.py)
#   mona                       the LTLf differential test against MONA (tests/lang/test_ltlf_mona.py)
#   neovim                     the documented editor setup, run headless (tests/lsp/test_neovim.py)
# Installed only where apt-get runs as root and something is missing; a failure is a warning.
set -uo pipefail
need=()
command -v chromium >/dev/null 2>&1 || need+=(chromium)
command -v chromedriver >/dev/null 2>&1 || need+=(chromium-driver)
command -v mona >/dev/null 2>&1 || need+=(mona)
command -v nvim >/dev/null 2>&1 || need+=(neovim)
[ ${#need[@]} -eq 0 ] && exit 0
if ! command -v apt-get >/dev/null 2>&1 || [ "$(id -u)" != 0 ]; then
    echo "note: not installing ${need[*]} (needs apt-get as root); their tests will skip"
    exit 0
fi
export DEBIAN_FRONTEND=noninteractive
if ! apt-get install -y -q --no-install-recommends "${need[@]}" >/dev/null 2>&1; then
    apt-get update -q >/dev/null 2>&1
    apt-get install -y -q --no-install-recommends "${need[@]}" >/dev/null 2>&1 \
        || echo "warning: could not install ${need[*]}; their tests will skip"
fi
exit 0
