"""The paper's baseline, its B-spline torque class: the splines, single shooting (penalised multistart
and the exact-gradient evaluator), and the class solved exactly by collocation. Imports: jump and below.
"""
