"""Writes the two-mass plant and the feedback controllers of scenarios/two-mass-feedback.toml.

Plant: ground -(k1, c0)- m1 -(k2)- m2, states [x1, x2, v1, v2], inputs the forces on m1 and m2
(N), outputs the accelerations (m/s^2) and velocities (m/s) of both masses.
Controllers: a static velocity feedback across the masses, u = -c (v1 - v2) on an
equal-and-opposite actuator pair (a dashpot c), and a one-state controller measuring the
acceleration of m2 only, K(s) = -g / (s + a) (velocity feedback above a rad/s), driving a
force on m1 (non-collocated).
"""

m1, m2, k1, k2, c0 = 2.0, 1.0, 2.0e4, 1.0e4, 10.0
c = 40.0          # N s/m, the dashpot of the velocity feedback
g, a = 30.0, 5.0  # the non-collocated controller: N s/m and rad/s

A = [
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
    [-(k1 + k2) / m1, k2 / m1, -c0 / m1, 0.0],
    [k2 / m2, -k2 / m2, 0.0, 0.0],
]
B = [[0.0, 0.0], [0.0, 0.0], [1.0 / m1, 0.0], [0.0, 1.0 / m2]]
C = [A[2], A[3], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
D = [B[2], B[3], [0.0, 0.0], [0.0, 0.0]]


def write(name, rows):
    r, k = len(rows), len(rows[0])
    with open(name, "w") as f:
        f.write("%%MatrixMarket matrix array real general\n")
        f.write("% two-mass feedback example, see make_plant.py\n")
        f.write(f"{r} {k}\n")
        for j in range(k):
            for i in range(r):
                f.write(f"{rows[i][j]!r}\n")


write("A.mtx", A)
write("B.mtx", B)
write("C.mtx", C)
write("D.mtx", D)
write("K_dashpot_D.mtx", [[-c, c]])
write("K_lowpass_A.mtx", [[-a]])
write("K_lowpass_B.mtx", [[1.0]])
write("K_lowpass_C.mtx", [[-g]])
# Positive velocity feedback across the masses (negative damping 60 N s/m): unstable.
write("K_negative_D.mtx", [[60.0, -60.0]])
