"""Settings dialog: gains (k_v, k_ψ, force cue), device, display; returns a :class:`Settings`.

Values outside what :class:`station.settings.Settings` accepts keep the dialog open with the
reason shown in red; the caller saves the accepted settings
(:func:`station.settings.save_settings`).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from PySide6.QtWidgets import (
    QComboBox,
    QDialog,
    QDialogButtonBox,
    QDoubleSpinBox,
    QFormLayout,
    QLabel,
    QSpinBox,
    QVBoxLayout,
    QWidget,
)

from haptics.device import DeviceKind
from station.settings import Settings, SettingsError

SPIN_FIELDS: dict[str, tuple[str, float, float, float, int]] = {
    "k_v": ("k_v, velocity gain [1/s] (eq. 6–8)", 0.1, 100.0, 0.5, 2),
    "k_psi": ("k_ψ, yaw-rate gain [rad/(s·m)] (eq. 10)", 0.1, 200.0, 0.5, 2),
    "force_k_p_N_per_m": ("K_p, centring spring [N/m] (≤ 0)", -500.0, 0.0, 1.0, 1),
    "force_k_d_Ns_per_m": ("K_d, damping [N·s/m] (≤ 0)", -50.0, 0.0, 0.5, 2),
    "force_k_e_N_per_m": ("K_e, tracking-error cue [N/m] (≥ 0)", 0.0, 1000.0, 5.0, 1),
    "plot_window_s": ("plot window [s]", 1.0, 600.0, 5.0, 0),
}
"""Field → (label, minimum, maximum, step, decimals)."""


class SettingsDialog(QDialog):
    """Edit a copy of ``settings``; :meth:`result_settings` after ``exec() == Accepted``."""

    def __init__(self, settings: Settings, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setWindowTitle("hapteleop settings")
        self._initial = settings
        self._result = settings
        form = QFormLayout()
        self.spins: dict[str, QDoubleSpinBox] = {}
        for name, (label, lo, hi, step, decimals) in SPIN_FIELDS.items():
            spin = QDoubleSpinBox()
            spin.setRange(lo, hi)
            spin.setSingleStep(step)
            spin.setDecimals(decimals)
            spin.setValue(getattr(settings, name))
            self.spins[name] = spin
            form.addRow(label, spin)
        self.device_box = QComboBox()
        self.device_box.addItems([k.value for k in DeviceKind])
        self.device_box.setCurrentText(settings.device.value)
        form.addRow("haptic device", self.device_box)
        self.deadman_spin = QSpinBox()
        self.deadman_spin.setRange(0, 15)
        self.deadman_spin.setValue(settings.deadman_button)
        form.addRow("dead-man button (bit)", self.deadman_spin)
        self.error_label = QLabel("")
        self.error_label.setStyleSheet("color:#c62828")
        self.error_label.setWordWrap(True)
        buttons = QDialogButtonBox(
            QDialogButtonBox.StandardButton.Ok | QDialogButtonBox.StandardButton.Cancel
        )
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)
        layout = QVBoxLayout(self)
        layout.addLayout(form)
        layout.addWidget(self.error_label)
        layout.addWidget(buttons)

    def edited(self) -> Settings:
        """The settings as edited; raises :class:`SettingsError` when they are invalid."""
        values: dict[str, Any] = {name: spin.value() for name, spin in self.spins.items()}
        return dataclasses.replace(
            self._initial,
            device=DeviceKind(self.device_box.currentText()),
            deadman_button=self.deadman_spin.value(),
            **values,
        )

    def accept(self) -> None:
        try:
            self._result = self.edited()
        except SettingsError as exc:
            self.error_label.setText(str(exc))
            return
        super().accept()

    def result_settings(self) -> Settings:
        """The accepted settings (the initial ones when cancelled)."""
        return self._result
