"""The Blender side of Music to Dance: settings, operators, the Dance panel."""

ADDON_ID = __package__.rpartition(".")[0]  # the extension's root package

from . import operators, panels, properties  # noqa: E402  (they read ADDON_ID)

_MODULES = (properties, operators, panels)


def register():
    for module in _MODULES:
        module.register()


def unregister():
    for module in reversed(_MODULES):
        module.unregister()
