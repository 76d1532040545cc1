extends: walker_frame_worlds
episode:
  max_steps: 10000
