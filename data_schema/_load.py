"""Read a JSON file into a pydantic model, with one-line errors naming the file and field."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TypeVar

from pydantic import BaseModel, ValidationError

from common.errors import ToonfaceError

M = TypeVar("M", bound=BaseModel)


def load_json_model(path: str | Path, model: type[M], what: str) -> M:
    """Validate the JSON document at ``path`` as ``model``.

    ``what`` names the document in messages ("clip manifest").  An error
    inside the ``clips`` list also names that clip's ``clip_id``.
    """
    path = Path(path)
    try:
        raw = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ToonfaceError(f"{what} not found", path=path) from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ToonfaceError(f"{what} is not valid JSON ({exc})", path=path) from None
    try:
        return model.model_validate(raw)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = list(err["loc"])
        where = ".".join(str(p) for p in loc)
        if len(loc) >= 2 and loc[0] == "clips" and isinstance(loc[1], int) and isinstance(raw, dict):
            try:
                where += f" (clip {raw['clips'][loc[1]].get('clip_id', '?')!r})"
            except (KeyError, IndexError, TypeError, AttributeError):
                pass
        raise ToonfaceError(f"{what}: {where}: {err['msg']}", path=path) from None
