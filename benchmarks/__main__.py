"""Run every ``benchmarks/bench_*.py`` module in turn."""
import importlib
import pkgutil
import sys
from pathlib import Path

here = Path(__file__).parent
names = sorted(m.name for m in pkgutil.iter_modules([str(here)]) if m.name.startswith('bench_'))
only = sys.argv[1:]
for name in names:
    if only and name not in only:
        continue
    print(f'\n===== benchmarks.{name} =====', flush=True)
    importlib.import_module(f'benchmarks.{name}').main()
