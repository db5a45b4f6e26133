"""Vehicle descriptions: airframe, controller gains, camera and mount of one vehicle, read from
its file (``assets/vehicles/*.json``) and told to the station over the link."""

DEFAULT_VEHICLE = "mk_quadro"
"""The vehicle of ``--vehicle`` when none is given: the paper's platform (kept here, free of
heavy imports, so the command line can show it without loading numpy)."""
