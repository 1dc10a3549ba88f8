"""The base of every settings section: strict types, no unknown keys, finite numbers."""

from pydantic import BaseModel, ConfigDict


class Settings(BaseModel):
    """A settings section of a scenario: strict types, no unknown keys, finite numbers."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)
