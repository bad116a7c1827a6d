# The formula of the authors' public code: no h, no sigma/v, rho = 1.107. Compatibility only.
preset: authors_code
overrides: {}
