name: golden
description: the golden structure
heights:
  - [1, 2, 3]
  - [0, 2, 0]
temporary:
  - [0, 0, 1]
  - [0, 0, 1]
entry: [0, 0]
