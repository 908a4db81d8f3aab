"""Reference eigenvalues from LAPACK (dgeev through numpy) for tests/eigen_reference.rs.

Run: python3 scripts/lapack_reference.py  (needs numpy)
"""
import numpy as np

m1, m2 = 210.0, 1870.0
m3 = 9.9 * m2
c, b, c0, c2, b2 = 100e3, 2e3, 9614e3, 1094e3, 2e3
A = np.diag([m1, m2, m3])
C = np.array([[c2, -c2, 0], [-c2, c2 + c0, -c0], [0, -c0, c0 + c]])
B = np.array([[b2, -b2, 0], [-b2, b2, 0], [0, 0, b]])
Ai = np.linalg.inv(A)
W = np.block([[-Ai @ B, -Ai @ C], [np.eye(3), np.zeros((3, 3))]])
ev = np.linalg.eigvals(W)
ev = ev[ev.imag >= 0]
for e in sorted(ev, key=lambda z: z.imag):
    print(f"({e.real:.15f}, {e.imag:.15f})")

# badly scaled, non-classically damped: ground -(1e9, 10)- m1 = 1e-3 -(1, 0.01)- m2 = 1
m1, m2, k1, k2, c1, c2 = 1e-3, 1.0, 1e9, 1.0, 10.0, 0.01
A = np.diag([m1, m2])
C = np.array([[k1 + k2, -k2], [-k2, k2]])
B = np.array([[c1 + c2, -c2], [-c2, c2]])
Ai = np.linalg.inv(A)
W = np.block([[-Ai @ B, -Ai @ C], [np.eye(2), np.zeros((2, 2))]])
for e in sorted([z for z in np.linalg.eigvals(W) if z.imag >= 0], key=lambda z: z.imag):
    print(f"({e.real!r}, {e.imag!r})")
