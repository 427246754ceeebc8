# The tutorial's study (docs/tutorial.md): planar3r's step response against the delay of the peers' angle
# links, for both splits: 4 delays × 2 splits = 8 lockstep points, a few seconds each in one process.
experiment: step-response
robot: planar3r
axes:
  angle:delay: [0ms, 20ms, 40ms, 60ms]
  pd-loop: [agent, drive]
