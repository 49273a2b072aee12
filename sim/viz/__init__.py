"""Figures: the paper-style run figures, ensemble bands, top views and animations."""
