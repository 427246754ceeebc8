# The step response of planar3r against the delay, jitter and loss of the peers' angle links, for both
# splits: 13 × 2 × 2 × 2 × 2 seeds = 208 lockstep points (`dic study docs/studies/delay-grid/study.yaml
# --out docs/studies/delay-grid`).
experiment: step-response
robot: planar3r
axes:
  angle:delay: [0ms, 5ms, 10ms, 15ms, 20ms, 25ms, 30ms, 35ms, 40ms, 45ms, 50ms, 55ms, 60ms]
  angle:jitter: [0ms, 5ms]
  angle:loss: [0%, 5%]
  pd-loop: [agent, drive]
seeds: [1, 2]
