"""Small dense linear algebra of the closed loop: LU with partial pivoting (real or complex), a
one-sided Jacobi SVD, and the damped solve of J^-1 b, allocation-free.

scipy's Radau factorises its two iteration matrices once and reuses them for many solves
(``lu_factor`` / ``lu_solve``, LAPACK getrf / getrs).  numba's ``np.linalg.solve`` refactorises on
every call and allocates, so the compiled Radau keeps its own factors.  Pivoting follows LAPACK:
the row of largest magnitude, measured as ``|re| + |im|`` for complex entries (i?amax), with
whole rows swapped.  One Python source serves float64 and complex128 (numba compiles each).
"""

from __future__ import annotations

import math

from numba import njit

from .jit import JIT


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


@njit(**JIT)
def damped_solve(A, b, out, sigma_min, W, piv, m, n):
    """out[:n] = A^-1 b for A (m, n), b (m,); damped least squares near a singularity.

    Undamped iff A is square and its smallest singular value s_min is >= ``sigma_min``: then
    ``A x = b`` by LU.  Else Nakamura's damped least squares, x = A^T (A A^T + sigma_min^2 1)^-1 b,
    which bounds |x| near a singularity at the cost of a residual.  The decision is made without
    an SVD where a bound settles it: s_min >= |det A| / (||A||_F^2 / (m - 1))^((m - 1) / 2)
    (AM-GM on the other singular values; det from the LU factors the solve needs anyway), and
    1 / ||A^-1||_F <= s_min <= sqrt(m) / ||A^-1||_F; a Jacobi SVD decides the rest.

    Scratch: W float64 (>= 4 m + 2, >= m), piv int64 (>= m); nothing is allocated.  Returns
    True when damped.
    """
    Mm = W[:m]
    Mi = W[m : 2 * m]
    Sc = W[2 * m : 4 * m + 2]
    if m == n:
        fro2 = 0.0
        for i in range(m):
            for j in range(m):
                Mm[i, j] = A[i, j]
                fro2 += A[i, j] * A[i, j]
        LU = Mm[:m, :m]
        info = lu_factor(LU, piv)
        if info == 0:
            det = 1.0
            for i in range(m):
                det *= abs(LU[i, i])
            if m == 1:
                undamped = det >= sigma_min
            else:
                undamped = det >= sigma_min * (fro2 / (m - 1)) ** (0.5 * (m - 1))
            if not undamped:
                inv2 = 0.0
                for j in range(m):
                    for i in range(m):
                        Mi[j, i] = 1.0 if i == j else 0.0
                    lu_solve(LU, piv, Mi[j, :m])
                    for i in range(m):
                        inv2 += Mi[j, i] * Mi[j, i]
                fro = math.sqrt(inv2)
                if 1.0 / fro >= sigma_min:
                    undamped = True
                elif math.sqrt(m) / fro >= sigma_min:
                    sv = Sc[2 * m, :m]
                    svd_jacobi(A, Sc[:m, :m], sv, Sc[m : 2 * m, :m], m, m)
                    smin = sv[0]
                    for i in range(1, m):
                        smin = min(smin, sv[i])
                    undamped = smin >= sigma_min
            if undamped:
                for i in range(m):
                    out[i] = b[i]
                lu_solve(LU, piv, out[:m])
                return False
    lam2 = sigma_min * sigma_min
    for i in range(m):
        for j in range(m):
            acc = 0.0
            for k in range(n):
                acc += A[i, k] * A[j, k]
            Mm[i, j] = acc + (lam2 if i == j else 0.0)
    LU = Mm[:m, :m]
    lu_factor(LU, piv)
    yv = Sc[2 * m + 1, :m]
    for i in range(m):
        yv[i] = b[i]
    lu_solve(LU, piv, yv)
    for k in range(n):
        acc = 0.0
        for i in range(m):
            acc += A[i, k] * yv[i]
        out[k] = acc
    return True


@njit(**JIT)
def eig_sym_jacobi(S, lam, V):
    """The eigenpairs of the symmetric S (n, n), by cyclic Jacobi rotations: lam (n,) the
    eigenvalues (unordered), V (n, n) orthonormal eigenvectors in its columns; S is overwritten
    (it ends diagonal).  Allocation-free, for the loops that run without numba's reference
    counting (LAPACK's eigh through numba allocates its workspace); n small (a robot's joints),
    to the precision of the rotations: off-diagonal mass below 1e-30 of the whole (or 60 sweeps).
    """
    n = S.shape[0]
    for i in range(n):
        for j in range(n):
            V[i, j] = 1.0 if i == j else 0.0
    for _sweep in range(60):
        off = 0.0
        tot = 0.0
        for i in range(n):
            tot += S[i, i] * S[i, i]
            for j in range(i + 1, n):
                off += S[i, j] * S[i, j]
        if off <= 1e-30 * (tot + off) or off == 0.0:
            break
        for p in range(n - 1):
            for q in range(p + 1, n):
                apq = S[p, q]
                if apq == 0.0:
                    continue
                theta = (S[q, q] - S[p, p]) / (2.0 * apq)
                t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    t = -t
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(n):  # columns p, q: S <- S G
                    skp = S[k, p]
                    skq = S[k, q]
                    S[k, p] = c * skp - s * skq
                    S[k, q] = s * skp + c * skq
                for k in range(n):  # rows p, q: S <- G^T S
                    spk = S[p, k]
                    sqk = S[q, k]
                    S[p, k] = c * spk - s * sqk
                    S[q, k] = s * spk + c * sqk
                S[p, q] = 0.0
                S[q, p] = 0.0
                for k in range(n):
                    vkp = V[k, p]
                    vkq = V[k, q]
                    V[k, p] = c * vkp - s * vkq
                    V[k, q] = s * vkp + c * vkq
    for i in range(n):
        lam[i] = S[i, i]
