#!/usr/bin/env bash
# setup_venv.sh: creates bench/.venv with casadi + numpy for bench/casadi_ref.py (the CasADi model: benchmark peer and tests/reference/ generator)
# and matplotlib for bench/plot_scaling.py.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
python3 -m venv "$here/.venv"
"$here/.venv/bin/python" -m pip install --upgrade pip
"$here/.venv/bin/python" -m pip install casadi numpy matplotlib
"$here/.venv/bin/python" -c 'import casadi, numpy, matplotlib; print("casadi", casadi.__version__, "numpy", numpy.__version__, "matplotlib", matplotlib.__version__)'
