"""Small dense linear algebra for the kernels: solves, null spaces, singular values."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from multipreview.kernels import NO_NRT


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def solve_square(A, b, x):
    """Solve ``A x = b`` (A is destroyed) by Gaussian elimination with partial pivoting.

    Returns False, leaving x undefined, when a pivot is below ``1e-14 max(1, max|A|)``.
    """
    m = b.shape[0]
    for k in range(m):
        x[k] = b[k]
    scale = 0.0
    for i in range(m):
        for j in range(m):
            scale = max(scale, abs(A[i, j]))
    for k in range(m):
        p = k
        for i in range(k + 1, m):
            if abs(A[i, k]) > abs(A[p, k]):
                p = i
        if abs(A[p, k]) <= 1e-14 * max(1.0, scale):
            return False
        if p != k:
            for j in range(m):
                A[k, j], A[p, j] = A[p, j], A[k, j]
            x[k], x[p] = x[p], x[k]
        for i in range(k + 1, m):
            f = A[i, k] / A[k, k]
            for j in range(k, m):
                A[i, j] -= f * A[k, j]
            x[i] -= f * x[k]
    for k in range(m - 1, -1, -1):
        s = x[k]
        for j in range(k + 1, m):
            s -= A[k, j] * x[j]
        x[k] = s / A[k, k]
    return True


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def _householder_apply(A, Qm, v, kk, n, m, vn2):
    """Apply the reflector ``I - 2 v v^T / |v|^2`` to A's columns kk.. and Qm's columns kk.."""
    for b in range(kk, m):
        s = 0.0
        for a in range(kk, n):
            s += v[a] * A[a, b]
        f = 2.0 * s / vn2
        for a in range(kk, n):
            A[a, b] -= f * v[a]
    for a in range(n):
        s = 0.0
        for c in range(kk, n):
            s += Qm[a, c] * v[c]
        f = 2.0 * s / vn2
        for c in range(kk, n):
            Qm[a, c] -= f * v[c]


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def householder_null_space(A, Qm, v):
    """Householder QR of ``A (n, m)`` (destroyed), m <= n, accumulating ``Qm (n, n)``.

    On return ``Qm[:, m:]`` is an orthonormal basis of the null space of ``A^T``
    (Eq. 17: N for ``A = J_n^T``). Returns ``(dmin, dmax)``, the smallest and largest
    column norms met during the factorisation: a small ratio flags a nearly
    rank-deficient A. ``v (n,)`` is scratch.
    """
    n, m = A.shape[0], A.shape[1]
    for a in range(n):
        for b in range(n):
            Qm[a, b] = 1.0 if a == b else 0.0
    dmax = 0.0
    dmin = np.inf
    for kk in range(m):
        nrm = 0.0
        for a in range(kk, n):
            nrm += A[a, kk] * A[a, kk]
        nrm = math.sqrt(nrm)
        alpha = -nrm if A[kk, kk] >= 0.0 else nrm
        dmax = max(dmax, nrm)
        dmin = min(dmin, nrm)
        for a in range(kk, n):
            v[a] = A[a, kk]
        v[kk] -= alpha
        vn2 = 0.0
        for a in range(kk, n):
            vn2 += v[a] * v[a]
        if vn2 <= 0.0:
            continue
        _householder_apply(A, Qm, v, kk, n, m, vn2)
    return dmin, dmax


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def _jacobi_rotate(B, p, qq, m):
    """One Jacobi rotation orthogonalising columns p, qq of B; returns their cosine (0: none)."""
    al = 0.0
    be = 0.0
    ga = 0.0
    for r in range(m):
        al += B[r, p] * B[r, p]
        be += B[r, qq] * B[r, qq]
        ga += B[r, p] * B[r, qq]
    if ga == 0.0 or al * be == 0.0:
        return 0.0
    rel = abs(ga) / math.sqrt(al * be)
    if rel <= 1e-15:
        return 0.0
    zeta = (be - al) / (2.0 * ga)
    t = (1.0 if zeta >= 0.0 else -1.0) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
    cs = 1.0 / math.sqrt(1.0 + t * t)
    sn = cs * t
    for r in range(m):
        bp = B[r, p]
        bq = B[r, qq]
        B[r, p] = cs * bp - sn * bq
        B[r, qq] = sn * bp + cs * bq
    return rel


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def jacobi_singular_values(B, sig):
    """Singular values of ``B (m, k)`` into ``sig (k,)`` by one-sided Jacobi (B is destroyed).

    Sweeps of rotations until every column pair's cosine is <= 1e-15 (at most 40);
    the values are the column norms, unsorted.
    """
    m, kd = B.shape[0], B.shape[1]
    for _sweep in range(40):
        off = 0.0
        for p in range(kd - 1):
            for qq in range(p + 1, kd):
                off = max(off, _jacobi_rotate(B, p, qq, m))
        if off <= 1e-15:
            break
    for c in range(kd):
        s = 0.0
        for r in range(m):
            s += B[r, c] * B[r, c]
        sig[c] = math.sqrt(s)


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def two_column_singular_values(B, sig):
    """Singular values of ``B (m, 2)`` in closed form into ``sig (2,)``, largest first.

    With the Gram entries ``a = |b0|^2, b = |b1|^2, c = b0 . b1``:
    ``sigma_1^2 = (a + b) / 2 + sqrt(((a - b) / 2)^2 + c^2)``, and the product
    ``sigma_1 sigma_2 = |b0 ^ b1| = sqrt(sum_{r<s} (B_r0 B_s1 - B_s0 B_r1)^2)``
    (Lagrange's identity: no cancellation, so a small sigma_2 keeps its relative
    accuracy); ``sigma_2 = |b0 ^ b1| / sigma_1``.
    """
    m = B.shape[0]
    a = 0.0
    b = 0.0
    c = 0.0
    for r in range(m):
        a += B[r, 0] * B[r, 0]
        b += B[r, 1] * B[r, 1]
        c += B[r, 0] * B[r, 1]
    wedge = 0.0
    for r in range(m):
        for s in range(r + 1, m):
            x = B[r, 0] * B[s, 1] - B[s, 0] * B[r, 1]
            wedge += x * x
    wedge = math.sqrt(wedge)
    half = 0.5 * (a - b)
    s1 = math.sqrt(0.5 * (a + b) + math.sqrt(half * half + c * c))
    sig[0] = s1
    sig[1] = wedge / s1 if s1 > 0.0 else 0.0


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def matmul(A, B):
    """``A @ B`` of small 2-D arrays by loops (any strides; no BLAS call).

    The sums run over the inner index in order, so a kernel can repeat one of these
    products' rows exactly (``kernels.control.meets`` repeats ``least_change``'s
    test); BLAS sums in an order of its own. Meant for the control law's sizes (a
    few tens of rows and columns).
    """
    m, k, n = A.shape[0], A.shape[1], B.shape[1]
    out = np.zeros((m, n))
    for i in range(m):
        for e in range(k):
            a = A[i, e]
            for j in range(n):
                out[i, j] += a * B[e, j]
    return out


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def matvec(A, x):
    """``A @ x`` of a small 2-D array and a vector by loops (as :func:`matmul`)."""
    out = np.zeros(A.shape[0])
    for i in range(A.shape[0]):
        acc = 0.0
        for e in range(A.shape[1]):
            acc += A[i, e] * x[e]
        out[i] = acc
    return out
