# Training over varied fleet sizes: the K_U = 8 layout of k8.yaml (252 users,
# 1342 m), each episode flying a fleet of a size drawn uniformly in 4..8 (the
# others grounded from slot 0: uav.active_min). Policies trained here are
# flown zero-shot at 12 (k12.yaml) by the attention actor, whose weights do
# not depend on the fleet size; an mlp actor cannot fly another size.
uav:
  count: 8
  active_min: 4
users:
  count: 252
area:
  size_m: 1342
gbs:
  x_m: 671
  y_m: 671
