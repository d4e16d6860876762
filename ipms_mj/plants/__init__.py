"""Plants: the ideal double integrators and the MuJoCo apparatus, each a `base.PlantProtocol`."""
