"""Matplotlib style sheets shipped with eelpipe (``matplotlib.style.use("eelpipe.styles.paper")``)."""
