"""Read, validate, shrink (``--quick``) and write the protocol config.

The embedded default lives in ``protocol/default/`` (the TOML and its data
files); ``toonface protocol init DIR`` copies all of it so the copy runs as
it is and can be edited.
"""

from __future__ import annotations

import shutil
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from common.atomic import atomic_write, output_folder
from common.errors import ToonfaceError
from data_schema.protocol import ProtocolConfig
from protocol.tomlwrite import dumps_toml

DEFAULT_NAME = "protocol.toml"


def default_dir() -> Path:
    """The folder of the embedded default config and its data files."""
    return Path(str(resources.files("protocol") / "default"))


def default_files() -> list[Path]:
    """The files ``protocol init`` copies (the config, its data, their credits)."""
    folder = default_dir()
    return sorted(p for p in folder.iterdir() if p.is_file() and p.suffix in (".toml", ".csv", ".md", ".wav"))


def _message(exc: ValidationError) -> str:
    err = exc.errors()[0]
    loc = [str(p) for p in err["loc"]]
    where = ".".join(loc) if loc else "(top level)"
    msg = err["msg"]
    if err["type"] == "extra_forbidden":
        msg = "unknown key (check its spelling against protocol init's documented copy)"
    return f"{where}: {msg}"


def config_from_dict(raw: dict[str, Any], source: str | Path) -> ProtocolConfig:
    """Validate a parsed config; ToonfaceError naming the file and key on any problem."""
    try:
        return ProtocolConfig.model_validate(raw)
    except ValidationError as exc:
        raise ToonfaceError(f"protocol config: {_message(exc)}", path=source) from None


def load_config(path: str | Path | None = None) -> tuple[ProtocolConfig, Path, Path]:
    """Read a protocol TOML (None: the embedded default).

    Returns
    -------
    (config, config_file, base)
        ``base`` is the folder relative file names are resolved against.
    """
    file = default_dir() / DEFAULT_NAME if path is None else Path(path)
    try:
        with file.open("rb") as fh:
            raw = tomllib.load(fh)
    except FileNotFoundError:
        raise ToonfaceError("protocol config not found", path=file) from None
    except IsADirectoryError:
        raise ToonfaceError("protocol config is a folder; give the .toml file", path=file) from None
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ToonfaceError(f"protocol config is not valid TOML ({exc})", path=file) from None
    return config_from_dict(raw, file), file, file.resolve().parent


def apply_quick(config: ProtocolConfig) -> ProtocolConfig:
    """The ``--quick`` config: same conditions, blocks, repetitions and questions;
    shorter, smaller clips and fewer simulated participants (``[quick]``)."""
    q = config.quick
    data = config.model_dump(mode="json")
    data["render"].update(seconds=q.seconds, width=q.width, height=q.height, samples=q.samples)
    data["simulation"].update(
        participants=q.participants,
        female=q.female,
        refined_participants=q.refined_participants,
        refined_female=q.refined_female,
    )
    data["comparison"]["sweep"] = list(q.sweep)
    for table in ("mocap", "artist"):
        for take in data[table]:
            if take.get("seconds") is not None:
                take["seconds"] = min(take["seconds"], q.seconds + 0.5)
    return config_from_dict(data, "[quick]")


def config_toml(config: ProtocolConfig, header: str = "") -> str:
    """The config as TOML (every key written, defaults included): what a run used."""
    data = config.model_dump(mode="json", exclude_none=True)
    return dumps_toml(data, header=header)


def write_effective_config(config: ProtocolConfig, base: Path, out: Path) -> Path:
    """Write the resolved config a stage hands to another stage's CLI (file names made absolute)."""
    data = config.model_dump(mode="json", exclude_none=True)
    for table in ("mocap", "artist"):
        for take in data[table]:
            if "file" in take:
                take["file"] = str((base / take["file"]).resolve())
    data["database"]["files"] = [str((base / f).resolve()) for f in data["database"]["files"]]
    data["audio"]["files"] = {k: str((base / v).resolve()) for k, v in data["audio"]["files"].items()}
    with atomic_write(out) as fh:
        fh.write(dumps_toml(data, header="# the config this run used (written by toonface protocol run)"))
    return out


def init_config(folder: str | Path, force: bool = False) -> list[Path]:
    """``toonface protocol init DIR``: copy the documented default config and its data to DIR."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ToonfaceError("exists and is not a folder", path=folder)
    for src in default_files():  # refused before anything is written
        if (folder / src.name).exists() and not force:
            raise ToonfaceError(f"{src.name} already exists there (use --force to overwrite)", path=folder)
    written = []
    with output_folder(folder):  # checked writable first; removed again if a copy fails
        for src in default_files():
            dest = folder / src.name
            with atomic_write(dest, "wb") as fh:
                with src.open("rb") as fin:
                    shutil.copyfileobj(fin, fh)
            written.append(dest)
    return written
