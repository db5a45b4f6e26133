"""Vehicle descriptions: airframe, controller gains, camera and mount of one vehicle, read from
its file (``assets/vehicles/*.json``) and told to the station over the link."""
