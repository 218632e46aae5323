#!/usr/bin/env bash
# The README's test command: make .venv if needed, install the package with its test extras,
# lint, and run the whole suite. Exits non-zero when anything fails or no test ran.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
PY=.venv/bin/python
"$PY" -m pip install --quiet --upgrade pip
"$PY" -m pip install --quiet -e ".[test,cluster,study]"
# The [study] extra must not downgrade numpy below 2 (rerun-sdk needs numpy >= 2).
"$PY" -c "import numpy, rerun, mealpy, niapy; assert int(numpy.__version__.split('.')[0]) >= 2, numpy.__version__"
"$PY" -m ruff check .
set +e
# -n auto: one pytest-xdist worker per core; loadgroup keeps a file on one worker (tests/conftest.py)
"$PY" -m pytest -q -n auto --dist loadgroup
status=$?
set -e
if [ "$status" -eq 5 ]; then
  echo "pytest collected no tests: failing" >&2
  exit 1
fi
exit "$status"
