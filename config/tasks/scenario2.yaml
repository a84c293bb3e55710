# NBV task on scenario 2 (paper Sec. IV-A): the POIs are the scene's
# (config/scenes/scenario2.yaml, four POIs of different sizes).
scene: scenario2
