#!/usr/bin/env bash
# Idempotent set-up: system LLVM for Mitsuba's LLVM variants, .venv, torch, the project.
# A second run does nothing unless pyproject.toml changed.
set -euo pipefail
cd "$(dirname "$0")/.."

PY=${PYTHON:-python3}
VENV=.venv
STAMP="$VENV/.mcdp-installed"

have_llvm() {  # any libLLVM >= 16 (each pattern tried on its own: one unmatched glob must not hide another)
  local p
  for p in '/usr/lib/x86_64-linux-gnu/libLLVM.so.1[6-9]*' '/usr/lib/x86_64-linux-gnu/libLLVM.so.[2-9][0-9]*' \
           '/usr/lib/llvm-1[6-9]/lib/libLLVM*.so*' '/usr/lib/llvm-[2-9][0-9]/lib/libLLVM*.so*'; do
    compgen -G "$p" >/dev/null && return 0
  done
  return 1
}
if ! have_llvm; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "[bootstrap] installing libllvm19 (Mitsuba llvm_ad_rgb needs LLVM >= 16)" >&2
    apt-get update -qq >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libllvm19 >/dev/null \
      || echo "[bootstrap] WARNING: libllvm19 install failed; rendering falls back to scalar_rgb" >&2
  else
    echo "[bootstrap] WARNING: no libLLVM >= 16 and cannot apt-get; rendering falls back to scalar_rgb" >&2
  fi
fi

# Headless Chromium + chromedriver (Debian packages, no browser download) for the report's browser test.
if ! { command -v chromium && command -v chromedriver; } >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "[bootstrap] installing chromium and chromium-driver (report browser test)" >&2
    apt-get update -qq >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver >/dev/null \
      || echo "[bootstrap] WARNING: chromium install failed; the report browser test will be skipped" >&2
  else
    echo "[bootstrap] WARNING: no chromium/chromedriver and cannot apt-get; the report browser test will be skipped" >&2
  fi
fi

[ -x "$VENV/bin/python" ] || "$PY" -m venv "$VENV"
want=$(cat pyproject.toml scripts/bootstrap.sh | sha256sum | cut -c1-16)
if [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$want" ]; then
  exit 0
fi
echo "[bootstrap] installing Python packages into $VENV" >&2
"$VENV/bin/python" -m pip install -q --upgrade pip
"$VENV/bin/python" -m pip show torch >/dev/null 2>&1 || "$VENV/bin/python" -m pip install -q torch==2.13.0
"$VENV/bin/python" -m pip install -q -e '.[dev]'
echo "$want" > "$STAMP"
