# The paper's: each training episode's object is drawn uniformly from the set.
name: uniform
episodes: 100
smoothing: 0.5
