#!/usr/bin/env bash
# Set up hiqarl in ./.venv on a fresh machine (idempotent): the CPU torch wheel first, then the
# package with its test extras. A plain `torch` requirement would pull a multi-GB CUDA build.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
[ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
if ! .venv/bin/python -c "import torch" 2>/dev/null; then
  .venv/bin/pip install -q "torch==2.13.0" || .venv/bin/pip install -q "torch>=2.1"
fi
.venv/bin/pip install -q -e ".[test]"
