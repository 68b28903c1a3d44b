"""How a pilot perceives motion: the vestibular model (eqs 16-21) and the score built on it."""
