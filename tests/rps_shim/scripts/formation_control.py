"""Formation control, testbed style: distance-based pentagon on a complete graph (rigid)."""

import numpy as np
import rps.robotarium as robotarium
from rps.utilities.barrier_certificates import create_uni_barrier_certificate_with_boundary
from rps.utilities.graph import completeGL, topological_neighbors
from rps.utilities.transformations import create_si_to_uni_mapping

np.random.seed(7)
N = 5
r = robotarium.Robotarium(number_of_robots=N, show_figure=True, sim_in_real_time=True)  # random start poses

L = completeGL(N)
angles = 2 * np.pi * np.arange(N) / N
shape = 0.4 * np.vstack((np.cos(angles), np.sin(angles)))
weights = np.linalg.norm(shape[:, :, None] - shape[:, None, :], axis=0)  # desired pairwise distances
gain = 2.0
si_to_uni_dyn, uni_to_si_states = create_si_to_uni_mapping()
uni_barrier_cert = create_uni_barrier_certificate_with_boundary()

for _ in range(900):
    x = r.get_poses()
    x_si = uni_to_si_states(x)
    dxi = np.zeros((2, N))
    for i in range(N):
        for j in topological_neighbors(L, i):
            e = x_si[:, j] - x_si[:, i]
            dxi[:, i] += gain * (np.linalg.norm(e) ** 2 - weights[i, j] ** 2) * e
    norms = np.linalg.norm(dxi, axis=0)
    dxi = np.where(norms > 0.1, dxi * 0.1 / np.maximum(norms, 1e-12), dxi)
    dxu = uni_barrier_cert(si_to_uni_dyn(dxi, x), x)
    r.set_velocities(np.arange(N), dxu)
    r.step()

x_si = uni_to_si_states(r.get_poses())
d = np.linalg.norm(x_si[:, :, None] - x_si[:, None, :], axis=0)
print(f"formation error: {np.max(np.abs(d - weights)):.3f} m")
r.step()
r.debug()
