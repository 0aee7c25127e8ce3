"""Writes the example plant of the README: a five-mass vertical model of a helicopter.

gearbox+mast+hub (900 kg) -- struts (2.0e7 N/m) -- cabin roof (2500 kg)
roof -- 3.0e7 N/m -- cockpit floor (1200 kg); roof -- 4.0e7 N/m -- cabin floor (1800 kg);
cockpit -- 1.5e7 N/m -- cabin; pilot seat (20 kg) -- seat support k_s = 2.0e5 N/m -- cockpit.
Free-free (no spring to ground): one rigid-body heave mode.
Rayleigh damping C = beta K with beta = 3.2e-4 s (about 2 % at 20 Hz; the seat support gets
c = 64 N s/m).
States [x; v] (m, m/s); inputs: vertical forces (N) on the gearbox (hub.fz), roof (roof.fz),
cockpit floor (cockpit.fz), cabin floor (cabin.fz) and seat (seat.fz);
outputs: vertical accelerations (m/s^2) of the five masses, a = M^-1 (f - K x - C v).
Run with python3 (numpy) from this folder; the .mtx files are committed.
"""
import numpy as np

m = np.diag([900.0, 2500.0, 1200.0, 1800.0, 20.0])
springs = [(0, 1, 2.0e7), (1, 2, 3.0e7), (1, 3, 4.0e7), (2, 3, 1.5e7), (4, 2, 2.0e5)]
k = np.zeros((5, 5))
for i, j, kk in springs:
    k[i, i] += kk; k[j, j] += kk; k[i, j] -= kk; k[j, i] -= kk
c = 3.2e-4 * k
mi = np.linalg.inv(m)
n = 5
a = np.block([[np.zeros((n, n)), np.eye(n)], [-mi @ k, -mi @ c]])
bf = np.eye(n)
b = np.vstack([np.zeros((n, n)), mi @ bf])
cm = np.hstack([-mi @ k, -mi @ c])
d = mi @ bf

def write(name, x):
    with open(name, "w") as f:
        f.write("%%MatrixMarket matrix array real general\n")
        f.write("% example plant, see make_plant.py\n")
        f.write(f"{x.shape[0]} {x.shape[1]}\n")
        for j in range(x.shape[1]):
            for i in range(x.shape[0]):
                f.write(repr(float(x[i, j])) + "\n")

for name, x in [("A.mtx", a), ("B.mtx", b), ("C.mtx", cm), ("D.mtx", d)]:
    write(name, x)
with open("inputs.txt", "w") as f:
    f.write("hub.fz\nroof.fz\ncockpit.fz\ncabin.fz\nseat.fz\n")
with open("outputs.txt", "w") as f:
    f.write("gearbox.az\nroof.az\ncockpit.az\ncabin.az\nseat.az\n")
