"""All Qt code of hapteleop (PySide6 + pyqtgraph): the station window and the replay viewer."""
