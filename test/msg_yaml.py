"""Test helper: messages from the YAML that ``ros2 topic pub`` takes (msg_examples/), and back."""

from aco_planner.ros.conversions import ConversionError
import yaml


def fill_message(msg, values: dict):
    """Set the fields of a message from a dict (the YAML of ``ros2 topic pub``), in place."""
    if not isinstance(values, dict):
        raise ConversionError(f'{type(msg).__name__}: expected a mapping, got {values!r}')
    types = msg.get_fields_and_field_types()
    for key, value in values.items():
        if key not in types:
            raise ConversionError(f'{type(msg).__name__} has no field {key!r}')
        current = getattr(msg, key)
        kind = types[key]
        if hasattr(current, 'get_fields_and_field_types'):
            fill_message(current, value)
        elif kind.startswith('sequence<') and '/' in kind:
            elem_cls = _element_class(msg, key)
            items = []
            for v in value:
                item = elem_cls()
                fill_message(item, v)
                items.append(item)
            setattr(msg, key, items)
        elif kind in ('sequence<uint8>', 'sequence<int8>') or kind.startswith('uint8['):
            setattr(msg, key, bytes(value) if kind != 'sequence<int8>' else list(value))
        else:
            setattr(msg, key, value)
    return msg


def _element_class(msg, key):
    import importlib
    slot_types = dict(zip(msg.__slots__, msg.SLOT_TYPES))
    t = slot_types['_' + key]
    vt = t.value_type
    mod = importlib.import_module('.'.join(vt.namespaces))
    return getattr(mod, vt.name)


def message_to_dict(msg):
    """Return the fields of a message as plain Python values (the inverse of fill_message)."""
    out = {}
    for key in msg.get_fields_and_field_types():
        v = getattr(msg, key)
        if hasattr(v, 'get_fields_and_field_types'):
            out[key] = message_to_dict(v)
        elif isinstance(v, (list, tuple)) and v and hasattr(v[0], 'get_fields_and_field_types'):
            out[key] = [message_to_dict(x) for x in v]
        elif isinstance(v, (bytes, bytearray)):
            out[key] = list(v)
        elif hasattr(v, 'tolist'):
            out[key] = v.tolist()
        elif isinstance(v, (list, tuple)):
            out[key] = list(v)
        else:
            out[key] = v
    return out


def message_from_yaml(path, msg_type):
    """Load a message of ``msg_type`` from a YAML file (safe loader)."""
    with open(path, encoding='utf-8') as fh:
        data = yaml.safe_load(fh)
    return fill_message(msg_type(), data or {})
