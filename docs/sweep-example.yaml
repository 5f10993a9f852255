# A small sweep: the study's 9x5 game, two drone planners, the tuned and the paper's guidance, two person models,
# and the sensor's false-positive rate varied. Run it with:  mars sweep docs/sweep-example.yaml --out sweep-out
game:
  grid: 9x5
  targets: 4
  drones: 1
  fn: 0.01
  cells_per_leg: 3
  episodes: 10
  seed: 0
planners: [mars, lawnmower]
guidance: [mars, mars-paper]
humans: [compliant, greedy]
vary:
  fp: [0.05, 0.1, 0.2]
