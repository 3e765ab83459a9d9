import time, resource, numpy as np
from fingernail.registration.error import registration_error, landmark_error_vs_truth
rng = np.random.default_rng(0)
n, p = 600, 120_000
F = np.column_stack([rng.uniform(-4, 4, n), rng.uniform(-4, 4, n), rng.uniform(-6, 0, n)])
G = rng.uniform(0, 255, (n, p)).astype(np.float32)
r0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t = time.perf_counter(); r = registration_error(G, F); dt = time.perf_counter() - t
r1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
fit = rng.uniform(0, 100, (n, 75, 2)); fin = rng.uniform(0, 100, (n, 400, 2)); nail = rng.uniform(0, 100, (n, 600, 2))
t = time.perf_counter(); e = landmark_error_vs_truth(fit, 30, fin, nail); dl = time.perf_counter() - t
print(f"regerror_s={dt:.2f} extra_rss_MB={(r1-r0)/1024:.0f} isolated={r.n_isolated} median_nb={np.median(r.n_neighbours):.0f} landmark_s={dl:.2f}")
