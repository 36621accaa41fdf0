"""The learned contact observer of Bolotnikova et al., Humanoids 2018 (docs/observer.md)."""
