"""Fill a ROS message from the YAML a ``ros2 topic pub`` / ``ros2 action send_goal`` command
line carries (what rosidl_runtime_py's set_message_fields does; that package is not here)."""

from __future__ import annotations

from typing import Any

__all__ = ['fill_message']


def fill_message(message: Any, values: dict[str, Any]) -> Any:
    """Set ``message``'s fields from ``values`` (nested dicts for nested messages); an unknown
    field is an AttributeError naming it. Returns the message."""
    fields = message.get_fields_and_field_types()
    for name, value in values.items():
        if name not in fields:
            raise AttributeError(f'{type(message).__name__} has no field {name!r}')
        if isinstance(value, dict):
            fill_message(getattr(message, name), value)
        else:
            kind = fields[name]
            if kind in ('double', 'float') and isinstance(value, int):
                value = float(value)
            setattr(message, name, value)
    return message
