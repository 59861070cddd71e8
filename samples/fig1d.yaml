# A termesc design file (grammars/design.schema.json).
name: fig1d
description: "Fig. 1D redrawn: a single-path additive structure, a hook that climbs to 6 and comes down"
# Single path: up column 0, along row 0, down column 4, out at (3, 4).
heights:
  - [5, 5, 6, 6, 6]
  - [4, 0, 0, 0, 5]
  - [3, 0, 0, 0, 4]
  - [2, 0, 0, 0, 3]
  - [1, 0, 0, 1, 2]
