# The Wisconsin bioenergetics model (Fish Bioenergetics 4.0, Deslauriers et al. 2017) with FB4's
# "Tilapia (adult)" parameter set (after Nitithamyong 1988): a broad temperature response
# (consumption optimal at 30 C, none above 37 C) where the Yang presets' is narrow. docs/model.md.
preset: tilapia_fb4
overrides: {}              # any coefficient of the bioenergetics model, e.g. {ED_food: 17000}
