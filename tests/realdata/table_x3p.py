"""Expected outcomes of the real ``.x3p`` files in ``tests/data/realdata/heightmaps/``.

One row per run of ``urushi roughness FILE --json ARGS`` (a file may have several rows, every
file has at least one). Keys of a row:

``file``      name in ``tests/data/realdata/heightmaps/``
``args``      extra CLI arguments (list of strings)
``expect``    JSON key → value: floats compared to ``rel`` (default 1e-9), ints and lists exactly
``refused``   regex the one ``urushi: error:`` line must match (exit 2), instead of ``expect``
``warnings``  regexes, one per ``urushi: warning:`` line, in order (default: no warning)
``ref``       where the expected numbers come from: ``peer`` (SOURCES.md, an independent reading:
              numpy eq. 2–7 for R, surfalize 0.19.2 for Sq) or ``urushi`` (a regression value of
              this version, checked by hand where a peer value exists for the same file)

Other formats get their own ``table_<name>.py`` beside this one with a ``ROWS`` list of the
same shape; ``test_heightmaps.py`` collects every table.
"""

#: The OpenGPS samples are 4 x 4 demonstration matrices with metre-sized relief: Urushi says so.
SDQ_45 = r"RMS slope Sdq = 45\.7 \(88\.7°\) is implausible .* the x3p file sets its own scale: check the instrument's export"
NOISE = r"the noise floor R_noise = .* reaches R = "

ROWS = [
    dict(file="x3ptools_testing.x3p", args=["--normals", "gradient"], ref="peer", rel=1e-8,
         expect={"R": 0.109674137, "n_valid": 600, "n_invalid_heights": 0}),
    dict(file="x3ptools_testing.x3p", args=["--normals", "gradient"], ref="peer", rel=1e-7,
         expect={"Sq_m": 11245.316e-6}),
    dict(file="x3ptools_testing.x3p", args=[], ref="urushi",
         expect={"R": 0.10993453749878224, "n_valid": 600}),
    # main.xml inside sample-land/, __MACOSX/ and .DS_Store entries (issue 14 defect 2); the
    # x3ptools mask.png beside the data is not part of ISO 25178-72 and is not read.
    dict(file="x3ptools_sample-land.x3p", args=["--normals", "gradient", "--crop", "112", "0", "304", "213"],
         ref="peer", rel=1e-9, expect={"R": 0.1401783037, "n_valid": 64752, "n_invalid_heights": 0}),
    dict(file="x3ptools_sample-land.x3p", args=["--normals", "gradient", "--crop", "112", "0", "304", "213"],
         ref="peer", rel=1e-7, expect={"Sq_m": 5.4686415e-6}),
    dict(file="x3ptools_sample-land.x3p", args=[], ref="urushi",
         expect={"n_points": 235008, "n_invalid_heights": 25292}),
    # How much the detrend choice moves R on a real scan (docs/roughness.md, "Detrending"): pca k=6.
    *[dict(file="x3ptools_sample-land.x3p", args=["--crop", "112", "0", "304", "213", "--detrend", spec],
           ref="urushi", rel=1e-4, expect={"R": value})
      for spec, value in (("plane", 0.1388979), ("poly:2", 0.1285759), ("moving-average:51", 0.1295092),
                          ("gaussian:80", 0.1126218), ("gaussian:25", 0.0909828))],
    # Sdq: central (default) against forward differences (surfalize's scheme) on the same region.
    dict(file="x3ptools_sample-land.x3p", args=["--crop", "112", "0", "304", "213", "--sdq-differences", "forward"],
         ref="urushi", rel=1e-6, expect={"Sdq": 0.1967935}),
    dict(file="x3ptools_sample-land.x3p", args=["--crop", "112", "0", "304", "213"],
         ref="urushi", rel=1e-6, expect={"Sdq": 0.1480999}),
    # XML data with one empty <Datum/>, and its binary twin with NaN and a valid-points mask.
    dict(file="openfmc_ISO5436-sample1.x3p", args=["--normals", "gradient"], ref="urushi",
         expect={"R": 0.7321782447576154, "Sq_m": 0.4409824326431509, "n_invalid_heights": 1},
         warnings=[SDQ_45, NOISE]),
    dict(file="openfmc_ISO5436-sample1_bin.x3p", args=["--normals", "gradient"], ref="urushi",
         expect={"R": 0.7321782447576154, "Sq_m": 0.4409824326431509, "n_invalid_heights": 1},
         warnings=[SDQ_45, NOISE]),
    # int16 XML data (Increment 0.001, Offset -0.5) with one missing point (issue 14 defect 1: its
    # binary twin with Record3/DataLink/ValidPointsLink is built in tests/core/test_x3p.py).
    dict(file="openfmc_ISO5436-sample4.x3p", args=[], ref="urushi",
         expect={"R": 0.7474697153582963, "Sq_m": 0.4410159279640008, "n_valid": 15, "n_invalid_heights": 1},
         warnings=[SDQ_45, NOISE]),
    dict(file="openfmc_ISO5436-sample2.x3p", args=[],
         refused=r"^urushi: error: openfmc_ISO5436-sample2\.x3p: feature type 'PCL' is not a surface \(SUR\); "
                 r"only areal height maps are supported$"),
    dict(file="openfmc_ISO5436-sample3.x3p", args=[],
         refused=r"^urushi: error: openfmc_ISO5436-sample3\.x3p: axis CY has AxisType 'A'; only incremental \(I\) "
                 r"X/Y axes are supported$"),
    # x3ptools writes its logo with heights of ~1e-13 m: Urushi reads it and names the unit problem.
    dict(file="x3ptools_csafe-logo.x3p", args=[], ref="urushi",
         expect={"R": 3.9930440240362184e-08, "n_valid": 310479},
         warnings=[r"Sdq = 4\.21e-08 is implausibly small"]),
    dict(file="x3ptools_pyramid.x3p", args=["--normals", "gradient"], ref="urushi",
         expect={"R": 0.8628876887513767, "Sq_m": 2.262741699796952, "n_valid": 25},
         warnings=[r"RMS slope Sdq = 3\.39 .* is implausible", NOISE]),
]
