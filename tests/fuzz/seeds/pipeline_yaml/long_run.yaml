# A run long enough to interrupt.
version: 1
max_in_flight: 4
nodes:
  - id: source
    stage: testing.counter_source
    params: {scans: 1000, tiles: 10}
  - id: delay
    stage: testing.delay
    inputs: {tile: source/tile}
    params: {min_ms: 5, max_ms: 5}
  - id: record
    stage: testing.order_recorder
    inputs: {tile: delay/tile}
