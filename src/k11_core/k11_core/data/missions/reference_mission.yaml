# K11 reference mission (paper §8): start w0 plus 10 science waypoints, rewards of Fig. 11.
# Positions are not given in the paper; they were chosen here (x east, y north, metres from w0) so that
#   * the whole tour, shortest open path from w0 through all 10 (exact Held-Karp DP), is
#     7786 m: order 1, 4, 6, 3, 5, 2, 8, 9, 10, 7 (between the 6.9 km range with the 0.1 A parasitic
#     load and the 8.2 km nominal range of §8.1);
#   * waypoints 4 (reward 20) and 9 (reward 30) are low-reward outliers, each a ~0.7 km detour;
#     dropping both gives 6379 m with the paper's reduced plan 1, 6, 3, 5, 2, 8, 10, 7, while dropping
#     only 4 needs 7089 m and only 9 needs 7076 m. By distance alone the paper's plan is the
#     unique reward-optimal choice for any budget from 6379 m to 7072 m.
# Checked by src/k11_core/test/test_mission.py.
name: reference
cruise_speed_m_s: 0.5
# gps_origin is optional (eqs 29-31); without it the rover parameters' origin is used.
start: {id: 0, x_m: 0.0, y_m: 0.0}
waypoints:
  - {id: 1, x_m: 660.0, y_m: 330.0, reward: 40}
  - {id: 2, x_m: 990.0, y_m: 2640.0, reward: 50}
  - {id: 3, x_m: 1650.0, y_m: 1490.0, reward: 30}
  - {id: 4, x_m: 1370.0, y_m: -20.0, reward: 20}
  - {id: 5, x_m: 1650.0, y_m: 2200.0, reward: 60}
  - {id: 6, x_m: 1430.0, y_m: 770.0, reward: 40}
  - {id: 7, x_m: -770.0, y_m: 1100.0, reward: 100}
  - {id: 8, x_m: 220.0, y_m: 2420.0, reward: 50}
  - {id: 9, x_m: -530.0, y_m: 2650.0, reward: 30}
  - {id: 10, x_m: -440.0, y_m: 1870.0, reward: 60}
