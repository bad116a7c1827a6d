# Temperature calibration of the paper's simulations (Topt 29.7, Tmin 27.64, Tmax 31.76).
preset: thailand
overrides: {}              # any GrowthParams field, e.g. {rho: 0.95}
