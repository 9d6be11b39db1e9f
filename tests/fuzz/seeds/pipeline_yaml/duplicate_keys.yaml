version: 1
nodes:
  - id: source
    stage: testing.counter_source
    params: {scans: 2, tiles: 3, scans: 5}
  - id: record
    stage: testing.order_recorder
    stage: testing.delay
    inputs: {tile: source/tile}
