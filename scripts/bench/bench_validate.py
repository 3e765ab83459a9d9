"""Benchmark: EigenNail repeated-split validation on 600 images x 40k pixels x 100 splits."""
import time, numpy as np
from fingernail.models import EigenNail
from fingernail.evaluation.validation import repeated_random_splits, validate
rng = np.random.default_rng(0)
n, d = 600, 40000
F = np.column_stack([rng.uniform(-4, 4, n), rng.uniform(-4, 4, n), rng.uniform(-6, 0, n)])
basis = rng.normal(size=(20, d)).astype(np.float32)
lat = np.hstack([F, rng.normal(size=(n, 17))]).astype(np.float32)
X = (150 + lat @ basis + rng.normal(scale=3, size=(n, d)).astype(np.float32)).astype(np.float32)
splits = repeated_random_splits(n, 100, 0.25, np.random.default_rng(1))
fac = EigenNail()
t = time.perf_counter(); g = fac.prepare(X); tg = time.perf_counter() - t
t = time.perf_counter(); r = validate(fac, X, F, splits, progress=False); tt = time.perf_counter() - t
t = time.perf_counter(); rp = validate(fac, X, F, splits[:3], progress=False, use_shortcut=False); tp = (time.perf_counter() - t) / 3
rf = validate(fac, X, F, splits[:3], progress=False)
dmax = float(np.nanmax(np.abs(rp.mean_error - rf.mean_error)))
print(f"gram_s={tg:.2f} validate_100_s={tt:.2f} plain_per_split_s={tp:.2f} max_diff_N={dmax:.1e} rms_overall_N={r.overall:.3f} k={fac.fit(X[:450], F[:450]).n_components}")
