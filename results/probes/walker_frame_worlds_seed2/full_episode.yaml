# validate --config: the run's preset over the paper's full 10,000-step episode
extends: walker_frame_worlds
episode:
  max_steps: 10000
