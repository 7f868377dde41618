"""Materials: the material records and the built-in library, equations of state, pressure-density relations, strength models."""
