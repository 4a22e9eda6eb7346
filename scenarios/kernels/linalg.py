"""Small dense linear algebra for the compiled loop: LU with partial pivoting, real or complex.

scipy's Radau factorises its two iteration matrices once and reuses them for many solves
(``lu_factor`` / ``lu_solve``, LAPACK getrf / getrs).  numba's ``np.linalg.solve`` refactorises on
every call and allocates, so the compiled Radau keeps its own factors.  Pivoting follows LAPACK:
the row of largest magnitude, measured as ``|re| + |im|`` for complex entries (i?amax), with
whole rows swapped.  One Python source serves float64 and complex128 (numba compiles each).
"""

from __future__ import annotations

from numba import njit

from ._layout import JIT


@njit(**JIT)
def _mag(x):
    return abs(x.real) + abs(x.imag)


@njit(**JIT)
def lu_factor(A, piv):
    """Factorise the square A (n, n) in place as P A = L U (L unit lower); piv (n,) int64.

    Returns 0, or k + 1 when the pivot of column k is exactly zero (then, as LAPACK, the
    factorisation goes on and a later solve gives non-finite values).
    """
    n = A.shape[0]
    info = 0
    for k in range(n):
        p = k
        amax = _mag(A[k, k])
        for i in range(k + 1, n):
            v = _mag(A[i, k])
            if v > amax:
                amax = v
                p = i
        piv[k] = p
        if amax == 0.0:
            if info == 0:
                info = k + 1
            continue
        if p != k:
            for j in range(n):
                tmp = A[k, j]
                A[k, j] = A[p, j]
                A[p, j] = tmp
        inv = 1.0 / A[k, k]
        for i in range(k + 1, n):
            A[i, k] *= inv
        for i in range(k + 1, n):
            a = A[i, k]
            if a != 0.0:
                for j in range(k + 1, n):
                    A[i, j] -= a * A[k, j]
    return info


@njit(**JIT)
def lu_solve(LU, piv, b):
    """Solve A x = b in place (b (n,) becomes x) with the factors of :func:`lu_factor`."""
    n = LU.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
    for i in range(1, n):
        acc = b[i]
        for j in range(i):
            acc -= LU[i, j] * b[j]
        b[i] = acc
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, n):
            acc -= LU[i, j] * b[j]
        b[i] = acc / LU[i, i]


@njit(**JIT)
def svd_jacobi(A, U, s, V, m, n):
    """Thin SVD of A[:m, :n] (m >= n) by one-sided Jacobi rotations (Hestenes 1958):
    A = U diag(s) V^T with U (m, n), s (n,), V (n, n) written into the given arrays.

    For the rare branches of the loop (a near-singular Jacobian, the RPY singularity): small
    matrices, high relative accuracy, and far less to compile than numba's LAPACK wrappers.
    Singular values are not sorted.
    """
    for i in range(m):
        for j in range(n):
            U[i, j] = A[i, j]
    for i in range(n):
        for j in range(n):
            V[i, j] = 1.0 if i == j else 0.0
    eps = 2.220446049250313e-16
    for _sweep in range(60):
        rotated = False
        for p in range(n - 1):
            for q in range(p + 1, n):
                alpha = 0.0
                beta = 0.0
                gamma = 0.0
                for i in range(m):
                    alpha += U[i, p] * U[i, p]
                    beta += U[i, q] * U[i, q]
                    gamma += U[i, p] * U[i, q]
                if abs(gamma) <= eps * (alpha * beta) ** 0.5 or gamma == 0.0:
                    continue
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)
                t = (1.0 if zeta >= 0.0 else -1.0) / (abs(zeta) + (1.0 + zeta * zeta) ** 0.5)
                c = 1.0 / (1.0 + t * t) ** 0.5
                sn = c * t
                for i in range(m):
                    up = U[i, p]
                    uq = U[i, q]
                    U[i, p] = c * up - sn * uq
                    U[i, q] = sn * up + c * uq
                for i in range(n):
                    vp = V[i, p]
                    vq = V[i, q]
                    V[i, p] = c * vp - sn * vq
                    V[i, q] = sn * vp + c * vq
        if not rotated:
            break
    for j in range(n):
        nrm = 0.0
        for i in range(m):
            nrm += U[i, j] * U[i, j]
        nrm = nrm**0.5
        s[j] = nrm
        if nrm > 0.0:
            for i in range(m):
                U[i, j] /= nrm
