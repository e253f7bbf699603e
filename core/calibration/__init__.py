"""R ↔ m calibration (eq. 13, both directions with intervals), its plot, and the sample library."""
