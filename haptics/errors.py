"""Exception root of the haptics package and its specific errors."""


class HapticsError(Exception):
    """Root of every error raised by :mod:`haptics` that a user can act on."""


class SdkNotFoundError(HapticsError):
    """The Force Dimension SDK library could not be found or loaded (message says how to fix)."""


class DhdError(HapticsError):
    """An SDK call failed: ``function`` returned −1; ``code`` and ``sdk_message`` are the SDK's
    thread-local last error (``dhdErrorGetLast``, ``dhdErrorGetLastStr``)."""

    def __init__(self, function: str, code: int, sdk_message: str, hint: str = "") -> None:
        self.function = function
        self.code = code
        self.sdk_message = sdk_message
        self.hint = hint
        text = f"{function} failed: {sdk_message} (SDK error {code})"
        super().__init__(f"{text}; {hint}" if hint else text)


class DeviceNotFoundError(DhdError):
    """No device found (``DHD_ERROR_NO_DEVICE_FOUND``, ``DHD_ERROR_NO_DRIVER_FOUND``)."""


class DevicePermissionError(DeviceNotFoundError):
    """A Force Dimension device is on the USB bus but the SDK cannot open it (the udev rule)."""


class DeviceInUseError(DhdError):
    """The device is already open in another process (``DHD_ERROR_DEVICE_IN_USE``)."""


class DeviceDisconnectedError(DhdError):
    """The device stopped answering (``DHD_ERROR_COM``, ``DHD_ERROR_TIMEOUT``): cable or power."""


class UnsupportedDeviceError(HapticsError):
    """The device opened is not of a type this driver accepts (e.g. not an omega.6)."""


class DeviceStateError(HapticsError):
    """A device method was called in the wrong state (e.g. reading before ``open``)."""


class MissingSymbolError(HapticsError):
    """An optional SDK function (3.10+) was called but the loaded SDK does not export it."""
