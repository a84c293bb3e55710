# NBV task on scenario 1 (paper Sec. IV-A): the POIs are the scene's
# (config/scenes/scenario1.yaml, three POIs of radius 0.2 m).
scene: scenario1
