"""One-line errors about the names a user lists for a plant FMU's reduced model (states, inputs,
parameters): near misses suggested by difflib."""
from __future__ import annotations

import difflib

from cosim.core.errors import InputError


def state_list_error(key_names, valid, what: str) -> InputError:
    """The one-line error for listed states that are not ``valid`` (the FMU's own)."""
    missing = [n for n in valid if n not in key_names]
    extra = [n for n in key_names if n not in valid]
    parts = []
    if extra:
        parts.append(f"'{extra[0]}' is not one{close_match(extra[0], valid)}")
    if missing:
        parts.append(f"missing {', '.join(missing)}")
    return InputError(f"model_parameters.states must list each of the FMU's {what} once "
                      f"({'; '.join(parts)}; valid: {', '.join(valid)})")


def close_match(name: str, valid) -> str:
    """" (did you mean 'x'?)" for a near miss among ``valid``, else ''."""
    close = difflib.get_close_matches(name, list(valid), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""
