# A fleet of K_U = 16 UAVs, over any scenario (the rule of k8.yaml):
# M = 28 (16 + 1) = 476 users, side 1000 sqrt(17 / 5) = 1844 m, the GBS at
# its centre.
#   envsim run --scenario urban --config deploy/configs/fleets/k16.yaml
uav:
  count: 16
users:
  count: 476
area:
  size_m: 1844
gbs:
  x_m: 922
  y_m: 922
