format: termesc.design
name: golden
description: the golden structure
layers:
  - ["###", ".#+"]
  - [".##", ".#."]
  - ["..#", "..."]
  - ["..+", "..."]
