"""Expected outcomes of the real instrument files (Sensofar, Wyko, Nanofocus, TrueMap, Digital
Surf, ISO SDF) in ``tests/data/realdata/heightmaps/``; row keys as in ``table_x3p.py``.

``peer`` values are those of ``../shared/realdata/SOURCES.md`` (numpy eq. 2–7 on gradient
normals for R, surfalize 0.19.2 after ``level()`` for Sq); ``urushi`` rows are regression
values of this version (default PCA normals). The files carry their units: no unit options.
"""

#: The PLU scan is steep (Sdq 3.7 at 0.33 µm pitch): Urushi warns about the slope and the noise floor.
PLU_WARNINGS = [r"RMS slope Sdq = 3\.7 ", r"the noise floor R_noise = .* reaches R = "]
OPD_REGION = ["--crop", "83", "0", "204", "150"]



def _peer(file: str, args: list[str], R: float, Sq_m: float, **more) -> list[dict]:
    """Two rows: R to the peer's 10 digits (rel 1e-9), Sq to its 8 digits (rel 1e-7)."""
    return [dict(file=file, args=["--normals", "gradient", *args], ref="peer", rel=1e-9, expect={"R": R, **more}),
            dict(file=file, args=["--normals", "gradient", *args], ref="peer", rel=1e-7, expect={"Sq_m": Sq_m})]


ROWS = [
    *[dict(row, warnings=PLU_WARNINGS) for row in _peer("surfalize_test_1.plu", [], 0.6512030296, 5.1659602e-6,
                                                         n_valid=442368, n_invalid_heights=0)],
    dict(file="surfalize_test_1.plu", args=["--height-unit", "um"],
         refused=r"surfalize_test_1\.plu: plu files carry their units and pitch; do not pass"),
    *_peer("surfalize_test_1.opd", OPD_REGION, 0.1077583293, 1.1979994e-6, n_valid=30600, n_invalid_heights=0),
    dict(file="surfalize_test_1.opd", args=[], ref="urushi", expect={"n_points": 353280, "n_invalid_heights": 809}),
    *_peer("surfalize_test_1.nms", [], 0.02063277485, 0.033514915e-6, n_valid=262144),
    *_peer("surfalize_test_1.tmd", [], 0.1349530711, 0.07434088e-6, n_valid=90000),
    *_peer("surfalize_test_uncompressed.sur", [], 0.2392085148, 0.055742564e-6, n_valid=262144),
    # Zygo MetroPro: heights by the Reference Guide, 1/8 of surfalize's (test_vendor_formats.py shows that 8x
    # these heights give the peer R 0.008105338238 and Sq 0.10667985 um of ../shared/realdata/SOURCES.md).
    dict(file="surfalize_test_1.dat", args=["--normals", "gradient"], ref="urushi",
         expect={"R": 0.001778668874157358, "Sq_m": 1.3334981370330638e-08, "n_valid": 307200}),
    dict(file="surfalize_test_ascii.sdf", args=["--normals", "gradient"], ref="urushi",
         expect={"R": 0.014358597252559795, "Sq_m": 1.0289929442289467e-08, "n_valid": 28}),
]
