# A fleet of K_U = 12 UAVs, over any scenario (the rule of k8.yaml):
# M = 28 (12 + 1) = 364 users, side 1000 sqrt(13 / 5) = 1612 m, the GBS at
# its centre. A size outside k4-8.yaml's training range: the zero-shot test.
uav:
  count: 12
users:
  count: 364
area:
  size_m: 1612
gbs:
  x_m: 806
  y_m: 806
