# Issue 26: a 1 km 2-D transit (seeded: 80 posts of 0.8-3 m over 1020 m x 100 m, and a 60 m wall
# from the south edge at x = 500 that the route must go round by its north end). Measured with
# run_scenario (README, "Long missions"); not in the test suite (about 5 min of wall time).
name: transit_1km_2d
bounds:
  x_min: -10.0
  y_min: -50.0
  x_max: 1010.0
  y_max: 50.0
start:
  x: 0.0
  y: 0.0
  yaw: 0.0
  depth: 2.0
goal:
  x: 1000.0
  y: 0.0
obstacles:
- type: circle
  center:
  - 491.93
  - -21.25
  radius: 0.95
- type: circle
  center:
  - 704.34
  - 25.05
  radius: 2.01
- type: circle
  center:
  - 628.94
  - -26.46
  radius: 2.02
- type: circle
  center:
  - 188.78
  - 0.53
  radius: 1.55
- type: circle
  center:
  - 943.92
  - 1.58
  radius: 1.25
- type: circle
  center:
  - 267.01
  - 4.03
  radius: 2.67
- type: circle
  center:
  - 343.66
  - 32.35
  radius: 1.33
- type: circle
  center:
  - 900.58
  - 18.32
  radius: 2.85
- type: circle
  center:
  - 932.68
  - -27.19
  radius: 2.34
- type: circle
  center:
  - 250.17
  - 9.11
  radius: 1.36
- type: circle
  center:
  - 462.56
  - -8.58
  radius: 0.94
- type: circle
  center:
  - 621.22
  - 14.07
  radius: 2.73
- type: circle
  center:
  - 704.48
  - -24.71
  radius: 2.16
- type: circle
  center:
  - 471.3
  - -17.26
  radius: 1.04
- type: circle
  center:
  - 79.4
  - 23.4
  radius: 1.48
- type: circle
  center:
  - 285.26
  - 21.87
  radius: 2.34
- type: circle
  center:
  - 245.73
  - 19.18
  radius: 2.3
- type: circle
  center:
  - 485.95
  - 4.78
  radius: 2.84
- type: circle
  center:
  - 592.35
  - 39.72
  radius: 2.16
- type: circle
  center:
  - 509.97
  - -19.68
  radius: 1.93
- type: circle
  center:
  - 822.52
  - -39.86
  radius: 1.28
- type: circle
  center:
  - 365.27
  - 18.66
  radius: 2.34
- type: circle
  center:
  - 216.24
  - -33.38
  radius: 1.32
- type: circle
  center:
  - 494.27
  - 26.56
  radius: 1.25
- type: circle
  center:
  - 329.91
  - 22.42
  radius: 0.87
- type: circle
  center:
  - 634.84
  - 34.78
  radius: 2.29
- type: circle
  center:
  - 261.09
  - 30.94
  radius: 1.28
- type: circle
  center:
  - 278.51
  - -13.14
  radius: 2.51
- type: circle
  center:
  - 399.55
  - 10.04
  radius: 1.49
- type: circle
  center:
  - 302.04
  - 26.76
  radius: 2.94
- type: circle
  center:
  - 903.63
  - -13.34
  radius: 1.08
- type: circle
  center:
  - 244.35
  - -26.6
  radius: 2.99
- type: circle
  center:
  - 890.42
  - -23.34
  radius: 2.38
- type: circle
  center:
  - 358.45
  - 0.7
  radius: 1.42
- type: circle
  center:
  - 88.3
  - -22.73
  radius: 0.82
- type: circle
  center:
  - 618.3
  - -12.13
  radius: 2.75
- type: circle
  center:
  - 653.92
  - 27.17
  radius: 1.84
- type: circle
  center:
  - 932.35
  - -13.91
  radius: 1.4
- type: circle
  center:
  - 885.52
  - 5.62
  radius: 1.78
- type: circle
  center:
  - 953.76
  - -16.62
  radius: 2.14
- type: circle
  center:
  - 374.52
  - 35.28
  radius: 2.99
- type: circle
  center:
  - 883.29
  - -12.46
  radius: 1.36
- type: circle
  center:
  - 43.01
  - -26.7
  radius: 2.22
- type: circle
  center:
  - 295.92
  - -4.34
  radius: 2.4
- type: circle
  center:
  - 848.43
  - -1.3
  radius: 2.89
- type: circle
  center:
  - 77.46
  - -2.07
  radius: 2.81
- type: circle
  center:
  - 179.07
  - 35.32
  radius: 1.64
- type: circle
  center:
  - 519.84
  - -29.08
  radius: 2.81
- type: circle
  center:
  - 211.42
  - -0.03
  radius: 2.95
- type: circle
  center:
  - 894.85
  - 36.73
  radius: 1.42
- type: circle
  center:
  - 414.18
  - 14.16
  radius: 1.98
- type: circle
  center:
  - 821.22
  - 39.69
  radius: 0.93
- type: circle
  center:
  - 388.21
  - 6.37
  radius: 2.37
- type: circle
  center:
  - 790.9
  - 36.63
  radius: 2.85
- type: circle
  center:
  - 761.57
  - -20.62
  radius: 2.2
- type: circle
  center:
  - 452.89
  - -1.92
  radius: 1.22
- type: circle
  center:
  - 128.98
  - -15.58
  radius: 2.83
- type: circle
  center:
  - 71.42
  - -11.45
  radius: 1.14
- type: circle
  center:
  - 433.84
  - 7.53
  radius: 1.31
- type: circle
  center:
  - 427.53
  - -1.77
  radius: 1.86
- type: circle
  center:
  - 529.95
  - -17.15
  radius: 1.19
- type: circle
  center:
  - 180.38
  - 14.66
  radius: 1.98
- type: circle
  center:
  - 571.86
  - -35.96
  radius: 2.34
- type: circle
  center:
  - 599.51
  - 15.33
  radius: 1.28
- type: circle
  center:
  - 784.8
  - -2.86
  radius: 0.9
- type: circle
  center:
  - 228.43
  - -38.1
  radius: 1.01
- type: circle
  center:
  - 326.46
  - -19.65
  radius: 2.99
- type: circle
  center:
  - 621.53
  - 33.51
  radius: 1.84
- type: circle
  center:
  - 972.56
  - -24.84
  radius: 2.68
- type: circle
  center:
  - 775.84
  - 25.01
  radius: 1.87
- type: circle
  center:
  - 724.9
  - 26.93
  radius: 1.26
- type: circle
  center:
  - 478.95
  - 29.32
  radius: 0.89
- type: circle
  center:
  - 56.59
  - -6.15
  radius: 2.42
- type: circle
  center:
  - 164.98
  - -4.58
  radius: 2.37
- type: circle
  center:
  - 417.07
  - -28.11
  radius: 2.48
- type: circle
  center:
  - 117.27
  - 16.91
  radius: 2.73
- type: circle
  center:
  - 749.23
  - 7.55
  radius: 2.43
- type: circle
  center:
  - 145.78
  - -4.45
  radius: 1.62
- type: circle
  center:
  - 960.09
  - 11.18
  radius: 2.98
- type: circle
  center:
  - 168.53
  - 38.72
  radius: 1.94
- type: polyline
  points:
  - - 500.0
    - -50.0
  - - 500.0
    - 10.0
  thickness: 0.5
