version: 1
nodes:
  - id: source
    stage: testing.counter_source
    params: {scans: -1}
  - id: delay
    stage: testing.dealy
    inputs: {tile: source/tile}
  - id: record
    stage: testing.order_recorder
    inputs: {tile: nowhere/tile}
