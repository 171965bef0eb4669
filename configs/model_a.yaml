# Model A: the robot with the thigh bi-articular spring (paper §IV-C). All numbers live in base.yaml.
extends: base.yaml
name: Model A
