"""Rule ignores for `usdsparkle validate`: `--ignore RULE` and a TOML config file.

The config file (`--config FILE`) says which rules to skip, everywhere or in some files:

    ignore = ["SparkleMaterialUnbound", "usdValidation:StageMetadataChecker"]

    [[ignore_in]]
    files = "props/legacy/**"      # a glob, matched against the path as given
    rules = ["SparkleInputType"]

A rule is named by its full name or by the part after the colon (SparkleMaterialUnbound).
"""
from __future__ import annotations

import fnmatch
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .problems import Problem


class IgnoreConfigError(ValueError):
    """A config file that cannot be read or does not have the documented shape."""


def rule_matches(rule: str, name: str) -> bool:
    """True when `name` (full or short) names `rule`."""
    return rule == name or rule.rsplit(":", 1)[-1] == name


@dataclass
class Ignores:
    everywhere: list[str] = field(default_factory=list)
    by_glob: list[tuple[str, list[str]]] = field(default_factory=list)

    def names(self) -> list[str]:
        return self.everywhere + [n for _, names in self.by_glob for n in names]

    def ignored(self, path: str, problem: Problem) -> bool:
        if any(rule_matches(problem.rule, n) for n in self.everywhere):
            return True
        posix = Path(path).as_posix()
        return any(fnmatch.fnmatch(posix, glob) and any(rule_matches(problem.rule, n)
                                                       for n in names)
                   for glob, names in self.by_glob)

    def unknown(self, known_rules: list[str]) -> list[str]:
        """The names that match none of `known_rules` (typos)."""
        return [n for n in dict.fromkeys(self.names())
                if not any(rule_matches(rule, n) for rule in known_rules)]


def load_ignores(config: Path | None, cli_names: tuple[str, ...]) -> Ignores:
    """The ignores of `--ignore` names plus those of the config file (if given)."""
    ignores = Ignores(everywhere=list(cli_names))
    if config is None:
        return ignores
    try:
        data = tomllib.loads(config.read_text(encoding="utf-8"))
    except OSError as exc:
        raise IgnoreConfigError(f"{config}: cannot read ({exc.strerror or exc})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise IgnoreConfigError(f"{config}: not TOML ({exc})") from None
    unknown_keys = set(data) - {"ignore", "ignore_in"}
    if unknown_keys:
        raise IgnoreConfigError(f"{config}: unknown keys {sorted(unknown_keys)}; expected "
                                "ignore = [...] and [[ignore_in]] tables")
    everywhere = data.get("ignore", [])
    if not isinstance(everywhere, list) or not all(isinstance(n, str) for n in everywhere):
        raise IgnoreConfigError(f"{config}: ignore must be a list of rule names")
    ignores.everywhere += everywhere
    for i, entry in enumerate(data.get("ignore_in", [])):
        files, rules = (entry.get("files"), entry.get("rules")) if isinstance(entry, dict) \
            else (None, None)
        if not isinstance(files, str) or not isinstance(rules, list) \
                or not all(isinstance(n, str) for n in rules):
            raise IgnoreConfigError(f"{config}: ignore_in[{i}] needs files = \"GLOB\" and "
                                    "rules = [\"RULE\", ...]")
        ignores.by_glob.append((files, rules))
    return ignores
