#!/usr/bin/env python3
"""default_opts.py: the Ipopt options plan sets for a config, as bare-C baseline flags (--opt name=value ...).

Usage: default_opts.py PLAN_BINARY [CONFIG.toml]

Asks plan itself (`plan --config CONFIG --print-config`), so that bench/run.sh always hands the
baseline the options plan really sets ("the floor with the same options"), whatever the source
looks like: the defaults plan prints as `# name = value` lines under `[solver.ipopt]`, then the
config's own `[solver.ipopt]` entries, which override them (later flags win in the baseline,
as later options win in plan). tol, max_iter and print_level are the baseline's own flags and
are not repeated here. Exits non-zero, printing nothing on stdout, if plan cannot print the config.
"""
import re
import subprocess
import sys

if len(sys.argv) < 2:
    sys.exit("usage: default_opts.py PLAN_BINARY [CONFIG.toml]")
plan = sys.argv[1]
config = sys.argv[2] if len(sys.argv) > 2 else "configs/default.toml"
text = subprocess.run([plan, "--config", config, "--print-config", "-q"], check=True,
                      capture_output=True, text=True).stdout
table = text.split("[solver.ipopt]", 1)[1] if "[solver.ipopt]" in text else ""
table = table.split("\n[", 1)[0]
pairs = []
for line in table.splitlines():
    m = re.fullmatch(r"#?\s*([A-Za-z0-9_]+)\s*=\s*(\S+)", line.strip())
    if m:
        pairs.append((m.group(1), m.group(2).strip('"')))
print(" ".join(f"--opt {k}={v}" for k, v in pairs))
