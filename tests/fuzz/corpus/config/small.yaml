scenario: rural
uav:
  count: 6
channel:
  eta_los_db: 0.5
