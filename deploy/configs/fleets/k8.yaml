# A fleet of K_U = 8 UAVs, over any scenario:
#   envsim run --scenario rural --config deploy/configs/fleets/k8.yaml
# Scaled so that a node serves as many users as in the paper and the users
# are as dense: the spec's clustered users form K_U + 1 groups, 28 users a
# group at K_U = 4 (140 users, 5 nodes), so M = 28 (K_U + 1) = 252; the area
# per group stays 1000^2 / 5 m^2, so the side is 1000 sqrt((K_U + 1) / 5) =
# 1342 m, the GBS at its centre. Everything else (R_comm 500 m, powers,
# channels, speeds) is the scenario's: with a larger area, R_comm now
# separates the fleet.
uav:
  count: 8
users:
  count: 252
area:
  size_m: 1342
gbs:
  x_m: 671
  y_m: 671
