"""``python -m elgen.bench``: the benchmark table (elgen.bench.suite)."""
from .suite import main

raise SystemExit(main())
