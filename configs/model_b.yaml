# Model B: the same robot without the thigh mechanism (paper §IV-C): the spring is removed.
extends: base.yaml
name: Model B
robot:
  spring: null
