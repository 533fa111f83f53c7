"""Post-processing of simulated time series (pure numpy): order tracking, speed-binned metrics."""
