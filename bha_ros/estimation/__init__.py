"""Estimating the arm's shape and tip pose from measured bellows lengths (pure code).

`constant_curvature` is the baseline (each section an arc from its three lengths);
`model_correction` adds the full model's deviation from constant curvature;
`estimator` combines them with the noise propagation that gives the covariance.
"""
