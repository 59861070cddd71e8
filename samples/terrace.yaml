name: terrace
description: "Three terraces given as voxel layers in a design file, each one block higher"
layers:
  - ["####", "####", "####"]
  - ["....", "####", "####"]
  - ["....", "....", "####"]
