#!/usr/bin/env python3
"""Prints the erf polynomials of src/special.rs (needs mpmath: pip install mpmath).

Three pieces of |x| < 6, each a Chebyshev interpolant in t in [-1, 1], written out
as monomial coefficients (lowest degree first):

  NEAR  |x| < 3:      erf(x) = x * P(t),              t = 2 x^2 / 9 - 1,  degree 22
  MID   3 <= |x| < 4: erf(x) = 1 - P(t),              t affine in |x|,     degree 16
  FAR   4 <= |x| < 6: erf(x) = 1 - exp(-x^2) * P(t),  t affine in |x|,     degree 16

NEAR and MID approximate erf and erfc directly, with an absolute error below 1e-16
and 5e-19 before rounding. In FAR, P fits erfcx = exp(x^2) erfc(x), so the error is
relative to erfc (below 1e-24 absolute): there erf is 1 minus a few units in the last
place, and only a nearly exact erfc rounds as a libm erf does.
"""
import mpmath as mp

mp.mp.prec = 200


def chebyshev_monomials(f, degree):
    """Monomial coefficients of the interpolant of f at the Chebyshev points."""
    n = degree + 1
    nodes = [mp.cos(mp.pi * (k + mp.mpf(1) / 2) / n) for k in range(n)]
    values = [f(t) for t in nodes]
    cheb = [
        2 * sum(values[k] * mp.cos(mp.pi * j * (k + mp.mpf(1) / 2) / n) for k in range(n)) / n
        for j in range(n)
    ]
    cheb[0] /= 2
    # T_0 = 1, T_1 = t, T_{j+1} = 2t T_j - T_{j-1}, as monomial coefficient lists
    basis = [[mp.mpf(1)], [mp.mpf(0), mp.mpf(1)]]
    while len(basis) < n:
        prev, last = basis[-2], basis[-1]
        nxt = [mp.mpf(0)] + [2 * v for v in last]
        nxt = [a - (prev[i] if i < len(prev) else 0) for i, a in enumerate(nxt)]
        basis.append(nxt)
    mono = [mp.mpf(0)] * n
    for j in range(n):
        for k, v in enumerate(basis[j]):
            mono[k] += cheb[j] * v
    return [float(v) for v in mono]


def near(t):
    x = mp.sqrt(9 * (t + 1) / 2)
    return 2 / mp.sqrt(mp.pi) if x == 0 else mp.erf(x) / x


def tail(lo, hi):
    lo, hi = mp.mpf(lo), mp.mpf(hi)
    return lambda t: mp.erfc((lo + hi) / 2 + t * (hi - lo) / 2)


def scaled_tail(lo, hi):
    lo, hi = mp.mpf(lo), mp.mpf(hi)

    def f(t):
        x = (lo + hi) / 2 + t * (hi - lo) / 2
        return mp.exp(x * x) * mp.erfc(x)

    return f


def show(name, coefficients):
    print(f"const {name}: [f64; {len(coefficients)}] = [")
    for c in coefficients:
        print(f"    {c!r},")
    print("];")


if __name__ == "__main__":
    show("NEAR", chebyshev_monomials(near, 22))
    show("MID", chebyshev_monomials(tail(3, 4), 16))
    show("FAR", chebyshev_monomials(scaled_tail(4, 6), 16))
