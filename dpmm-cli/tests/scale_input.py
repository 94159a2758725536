#!/usr/bin/env python3
# Input of the README's scale table: 2-D trajectories of 23 points (44 rows of the linear system) from 5
# attractor behaviours, for the m x 44 x 71 scale run of issue 18.
import random, sys
m = int(sys.argv[1]); out = sys.argv[2]
rng = random.Random(18)
att = [(0.2, 0.2), (0.8, 0.2), (0.5, 0.8), (0.2, 0.7), (0.8, 0.7)]
with open(out, "w") as f:
    f.write("trajectory,t,x,y\n")
    for i in range(m):
        a = att[i % 5]
        x, y = rng.random(), rng.random()
        rows = []
        for t in range(23):
            rows.append(f"t{i},{t},{x + rng.gauss(0, 0.005):.6f},{y + rng.gauss(0, 0.005):.6f}\n")
            x += 0.15 * (a[0] - x) + rng.gauss(0, 0.003)
            y += 0.15 * (a[1] - y) + rng.gauss(0, 0.003)
        f.write("".join(rows))
