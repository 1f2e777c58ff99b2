#!/usr/bin/env python3
"""default_opts.py: plan's built-in Ipopt options as bare-C baseline flags (--opt name=value ...).

Reads DEFAULT_IPOPT_OPTIONS from src/planner.rs, so that bench/run.sh always hands the baseline
the same options plan sets by itself ("the floor with the same options"). Prints nothing when
the constant is absent (plan then sets only tol, max_iter and print_level, as the baseline does).
"""
import re
import sys

src = open(sys.argv[1] if len(sys.argv) > 1 else "src/planner.rs").read()
m = re.search(r"DEFAULT_IPOPT_OPTIONS[^=]*=\s*\[(.*?)\];", src, re.S)
pairs = re.findall(r'\(\s*"([A-Za-z0-9_]+)"\s*,\s*"?([^)"\s]+)"?\s*\)', m.group(1)) if m else []
print(" ".join(f"--opt {k}={v}" for k, v in pairs))
