"""Deep RL on the same fish: the gymnax environment (``gymnax_env``, the [gymnax] extra) and
rejax's agents on it (``deeprl``, the [deeprl] extra). Neither is imported by ``import aquajax``."""
