# The paper's fleet, K_U = 4, by the rule of k8.yaml (M = 28 (K_U + 1) = 140
# users, side 1000 sqrt(5 / 5) = 1000 m, the GBS at the centre): the
# scenarios' own sizes, written out so that a study can fly a policy trained
# on another fleet (k4-8.yaml, say) at 4 UAVs as an evaluation fleet.
uav:
  count: 4
users:
  count: 140
area:
  size_m: 1000
gbs:
  x_m: 500
  y_m: 500
