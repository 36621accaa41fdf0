"""Motion generators: plugins that move posture targets (scripted sequences, random set-points)."""
