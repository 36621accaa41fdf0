"""The compliance law of Bolotnikova et al. (Humanoids 2018, Eq. 1) driven by a contact observer."""
