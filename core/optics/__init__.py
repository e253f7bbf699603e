"""Optics: microfacet distributions and shadowing (eq. 8–11), the GGX match for Principled,
and spectra → Rec.709 colour (eq. 14)."""
