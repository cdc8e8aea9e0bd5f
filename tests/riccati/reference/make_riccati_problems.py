#!/usr/bin/python3
"""Writes data/riccati/*.json: CAREX/DAREX benchmark problems with closed-form solutions.

Definitions: Abels & Benner, CAREX/DAREX benchmark collections (SLICOT BB01AD / BB02AD,
Benner, Laub, Mehrmann SPC 95_22 / 95_23), default parameters. Each file is what
`vsds riccati --problem FILE [--discrete]` reads; "X_exact" is the closed-form stabilizing
solution evaluated here in double precision (exact rationals / square roots; for CAREX 3.2 a
cosine sum). "discrete" says which equation; the peer-comparison script feeds the same files to
Octave and SciPy.

Run: /usr/bin/python3 tests/riccati/reference/make_riccati_problems.py
"""
import json
import math
import os

OUT = os.path.join(os.path.dirname(__file__), "..", "..", "..", "data", "riccati")


def write(name, problem):
    problem["format"] = "vsds.riccati/1"
    problem["name"] = name
    with open(os.path.join(OUT, name + ".json"), "w") as f:
        json.dump(problem, f, indent=1)
        f.write("\n")


def scale(m, s):
    return [[s * v for v in row] for row in m]


def main():
    os.makedirs(OUT, exist_ok=True)
    # CAREX 1.1 (Laub 1979, Ex. 1): X = [[2, 1], [1, 2]].
    write("carex_1_1", {
        "source": "CAREX 1.1 (BB01AD NR=(1,1)): Laub 1979, Example 1",
        "discrete": False,
        "A": [[0, 1], [0, 0]], "B": [[0], [1]], "R": [[1]], "Q": [[1, 0], [0, 2]],
        "X_exact": [[2, 1], [1, 2]]})
    # CAREX 1.2 (Laub 1979, Ex. 2): X = (1 + sqrt 2) [[9, 6], [6, 4]].
    write("carex_1_2", {
        "source": "CAREX 1.2 (BB01AD NR=(1,2)): Laub 1979, Example 2",
        "discrete": False,
        "A": [[4, 3], [-4.5, -3.5]], "B": [[1], [-1]], "R": [[1]], "Q": [[9, 6], [6, 4]],
        "X_exact": scale([[9, 6], [6, 4]], 1 + math.sqrt(2))})
    # CAREX 2.3 (Kenney/Laub/Wette 1989, Ex. 2), eps = 1e6: ill conditioned as eps grows.
    eps = 1e6
    s = math.sqrt(1 + 2 * eps)
    write("carex_2_3", {
        "source": "CAREX 2.3 (BB01AD NR=(2,3)), eps = 1e6: Kenney, Laub, Wette 1989, Example 2",
        "discrete": False, "parameter": eps,
        "A": [[0, eps], [0, 0]], "G": [[0, 0], [0, 1]], "Q": [[1, 0], [0, 1]],
        "X_exact": [[s / eps, 1], [1, s]]})
    # CAREX 3.2 (Laub 1979, Ex. 5), n = 64: circulant A = tridiag(1, -2, 1) with corners 1,
    # G = Q = I. X is circulant with eigenvalues su_k = l_k + sqrt(l_k^2 + 1), l_k = -2 + 2 cos(2 pi k/n).
    n = 64
    su = [math.sqrt(5 - 8 * math.cos(2 * math.pi * k / n) + 4 * math.cos(2 * math.pi * k / n) ** 2)
          - 2 + 2 * math.cos(2 * math.pi * k / n) for k in range(n)]
    col = [sum(su[k] * math.cos(2 * math.pi * k * d / n) for k in range(n)) / n for d in range(n)]
    A = [[0.0] * n for _ in range(n)]
    for i in range(n):
        A[i][i] = -2.0
        A[i][(i + 1) % n] = 1.0
        A[i][(i - 1) % n] = 1.0
    I = [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]
    X = [[col[(i - j) % n] for j in range(n)] for i in range(n)]
    write("carex_3_2", {
        "source": "CAREX 3.2 (BB01AD NR=(3,2)), n = 64: Laub 1979, Example 5 (circulant)",
        "discrete": False, "A": A, "G": I, "Q": I, "X_exact": X})
    # DAREX 1.1 (Van Dooren 1981, Ex. II): X = (1 + sqrt 5)/2 [[9, 6], [6, 4]].
    write("darex_1_1", {
        "source": "DAREX 1.1 (BB02AD NR=(1,1)): Van Dooren 1981, Example II",
        "discrete": True,
        "A": [[4, 3], [-4.5, -3.5]], "B": [[1], [-1]], "R": [[1]], "Q": [[9, 6], [6, 4]],
        "X_exact": scale([[9, 6], [6, 4]], (1 + math.sqrt(5)) / 2)})
    # DAREX 1.3 (Jonckheere 1981): singular R = 0, X = I.
    write("darex_1_3", {
        "source": "DAREX 1.3 (BB02AD NR=(1,3)): Jonckheere 1981, R = 0 (singular)",
        "discrete": True,
        "A": [[2, -1], [1, 0]], "B": [[1], [0]], "R": [[0]], "Q": [[0, 0], [0, 1]],
        "X_exact": [[1, 0], [0, 1]]})
    # DAREX 2.1 (Gudmundsson/Kenney/Laub 1992), eps = 1e6: X = diag(1, 1 + eps^2).
    eps = 1e6
    write("darex_2_1", {
        "source": "DAREX 2.1 (BB02AD NR=(2,1)), eps = 1e6: Gudmundsson, Kenney, Laub 1992",
        "discrete": True, "parameter": eps,
        "A": [[0, eps], [0, 0]], "B": [[0], [1]], "R": [[1]], "Q": [[1, 0], [0, 1]],
        "X_exact": [[1, 0], [0, 1 + eps * eps]]})


if __name__ == "__main__":
    main()
