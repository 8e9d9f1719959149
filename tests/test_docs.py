"""Docs that cannot rot: every command a README or doc shows is parsed and validated.

Commands are taken from fenced code blocks (a line, or a ``$ ``-prompted line) and from
inline code spans that start with a project command. Each one is checked against the real
thing: make targets and variables against the Makefile; ``myrmex_launch``, ``experiments``,
``myrmex_bag`` and ``posture_rerun`` through their own argument parsers, with scenario,
experiment and node-parameter names checked against the code that defines them;
``ros2 run`` / ``ros2 launch`` against the packages' executables, launch files, launch
arguments and parameter tables. Placeholders (``DIR``, ``<name>``, ``...``) are left alone.
Links to files must point inside the repository, and nothing may point at ``shared/``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
import contextlib
import importlib
import importlib.util
import io
from pathlib import Path
import re
import shlex
from typing import Any

import pytest

from support.params import PARAM_TABLES, param_table

REPO = Path(__file__).resolve().parents[1]
DOCS = sorted({*REPO.glob('*.md'), *REPO.glob('docs/**/*.md'), *REPO.glob('src/*/README*.md'),
               *REPO.glob('src/*/docs/**/*.md'), *REPO.glob('docker/*.md')})
PROJECT_COMMANDS = ('make', 'myrmex_launch', 'experiments', 'myrmex_bag', 'posture_rerun',
                    'ros2', 'generate_urdf', 'python', 'scripts/rosenv')
MENTION = 'mention: '  # an inline code span: required arguments may be left out
PLACEHOLDER = re.compile(r'^(<.*>|[A-Z][A-Z0-9_]*|\.\.\.|…|X|N)$')


def _is_placeholder(word: str) -> bool:
    value = word.rsplit(':=', maxsplit=1)[-1].rsplit('=', maxsplit=1)[-1]
    return bool(PLACEHOLDER.match(value)) or '<' in word or '...' in word


def commands_in(path: Path) -> Iterator[tuple[int, str]]:
    """(line number, command) of every project command shown in ``path``."""
    fence = None
    for number, line in enumerate(path.read_text(encoding='utf-8').splitlines(), 1):
        stripped = line.strip()
        if stripped.startswith('```'):
            fence = None if fence is not None else stripped[3:].strip()
            continue
        if fence is not None:
            if fence not in ('', 'sh', 'bash', 'console', 'shell', 'text'):
                continue
            text = stripped[2:] if stripped.startswith('$ ') else stripped
            if text.split(' ', 1)[0] in PROJECT_COMMANDS:
                yield number, text
            continue
        for span in re.findall(r'`([^`]+)`', line):
            if span.split(' ', 1)[0] in PROJECT_COMMANDS and ' ' in span:
                yield number, MENTION + span


def all_commands() -> list[tuple[str, str]]:
    return [(f'{p.relative_to(REPO)}:{n}', c) for p in DOCS for n, c in commands_in(p)]


# ---- what the code defines ------------------------------------------------------------

def scenario_names() -> set[str]:
    from myrmex_sim import scenarios

    return set(scenarios.SCENARIOS)


def experiment_names() -> set[str]:
    from myrmex_bringup.experiments.spec import EXPERIMENTS

    return set(EXPERIMENTS)


def console_scripts() -> dict[str, str]:
    """Executable name -> package, from every setup.py."""
    found = {}
    for setup in REPO.glob('src/*/setup.py'):
        for name in re.findall(r"'([A-Za-z0-9_]+) = [A-Za-z0-9_.]+:[a-z_]+'", setup.read_text()):
            found[name] = setup.parent.name
    return found


def make_targets_and_variables() -> tuple[set[str], set[str]]:
    text = (REPO / 'Makefile').read_text()
    targets = set(re.findall(r'^([a-z][a-z0-9_-]*):', text, re.M))
    variables = set(re.findall(r'\$\((?:or |if )?\$?\(?([A-Z_]+)\)', text))
    return targets, variables


_MENTION_ONLY = False


def _parse_with(parse: Callable[[list[str]], Any], argv: list[str]) -> Any:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            return parse(argv)
        except SystemExit as exc:
            if exc.code in (0, None):
                return None
            message = err.getvalue().strip().splitlines()[-1]
            if _MENTION_ONLY and 'arguments are required' in message:
                return None
            raise AssertionError(message) from None


def _check_override(text: str) -> None:
    """As ``myrmex_launch`` checks it (``myrmex_bringup.overrides``); a placeholder value is
    checked for its parameter's name only."""
    from myrmex_bringup.graph import parse_override
    from myrmex_bringup.overrides import NODE_PARAMETERS, check_node_values

    node, param, value = parse_override(text)
    assert node in PARAM_TABLES, f'{node!r} is not a node of the graph'
    if _is_placeholder(text):
        assert param in {s.name for s in param_table(node)} | set(NODE_PARAMETERS), (
            f'{node} has no parameter {param!r}')
        return
    try:
        check_node_values(node, {param: value})
    except ValueError as exc:
        raise AssertionError(str(exc)) from None


def _check_scenario(name: str) -> None:
    if name and not _is_placeholder(name):
        assert name in scenario_names(), (
            f'{name!r} is not a scenario ({", ".join(sorted(scenario_names()))})')


# ---- one checker per command -------------------------------------------------------------

def check_make(words: list[str]) -> None:
    targets, variables = make_targets_and_variables()
    for word in words:
        if '=' in word:
            name, _, value = word.partition('=')
            assert name in variables, f'make has no variable {name}'
            if name in ('EXPERIMENT', 'SCENARIO') and not _is_placeholder(value):
                assert value in experiment_names() | {'all'}, f'{value!r}: no such experiment'
        elif not _is_placeholder(word):
            assert word in targets, f'make has no target {word!r}'


def check_myrmex_launch(words: list[str]) -> None:
    from myrmex_bringup import launch_command

    args = _parse_with(launch_command._parse_args, words)
    if args is None:
        return
    _check_scenario(args.scenario or '')
    for text in args.overrides:
        if not _is_placeholder(text):
            _check_override(text)


def check_experiments(words: list[str]) -> None:
    from myrmex_bringup.experiments import cli

    args = _parse_with(cli._parse, words)
    if args is not None and args.name is not None and not _is_placeholder(args.name):
        assert args.name in experiment_names() | set(cli.COMMANDS), (
            f'{args.name!r}: no such experiment')


def check_myrmex_bag(words: list[str]) -> None:
    from myrmex_bag import cli

    _parse_with(cli._parser().parse_args, [w for w in words if w != '--ros-args'])


def check_posture_rerun(words: list[str]) -> None:
    from myrmex_control import rerun

    _parse_with(rerun.parser().parse_args, words)


def _ros_args(words: list[str]) -> tuple[list[str], list[str]]:
    """(-p name:=value parameters, -r remappings) after ``--ros-args``."""
    params, remaps = [], []
    if '--ros-args' in words:
        rest = words[words.index('--ros-args') + 1:]
        for flag, value in zip(rest, rest[1:], strict=False):
            if flag == '-p':
                params.append(value)
            elif flag == '-r':
                remaps.append(value)
    return params, remaps


def check_ros2(words: list[str]) -> None:
    if not words or words[0] not in ('run', 'launch'):
        return  # ros2 topic / param / bag ...: stock tools, not ours
    scripts = console_scripts()
    if len(words) < 3 or not words[1].startswith('myrmex_') or _is_placeholder(words[2]):
        return  # a partial mention, a placeholder, or another project's package
    if words[0] == 'run':
        package, executable = words[1], words[2]
        assert scripts.get(executable) == package, (
            f'{package} has no executable {executable!r} (it is in {scripts.get(executable)})')
        params, _ = _ros_args(words)
        for text in params:
            if executable in PARAM_TABLES and not _is_placeholder(text):
                _check_override(f'{executable}:{text}')
        if executable == 'myrmex_launch':
            check_myrmex_launch(words[3:])
        return
    from myrmex_bringup.graph import HARDWARE_CHOICES
    from myrmex_bringup.launch_actions import LAUNCH_ARGUMENTS

    package, launch_file = words[1], words[2]
    assert (REPO / 'src' / package / 'launch' / launch_file).is_file(), (
        f'no launch file {package}/launch/{launch_file}')
    declared = {name for name, *_ in LAUNCH_ARGUMENTS}
    for word in words[3:]:
        name, _, value = word.partition(':=')
        assert name in declared, f'{launch_file} has no argument {name!r}'
        if name == 'scenario':
            _check_scenario(value)
        if name == 'hardware' and not _is_placeholder(value):
            assert value in HARDWARE_CHOICES, f'hardware:={value} is not one of {HARDWARE_CHOICES}'
        if name == 'overrides' and value:
            for text in shlex.split(value):
                _check_override(text)


def check_python(words: list[str]) -> None:
    if words[:1] == ['-m']:
        assert importlib.util.find_spec(words[1]) is not None, f'no module {words[1]}'
    elif words and words[0].endswith('.py'):
        assert (REPO / words[0]).is_file(), f'no file {words[0]}'


CHECKERS: dict[str, Callable[[list[str]], None]] = {
    'make': check_make,
    'myrmex_launch': check_myrmex_launch,
    'experiments': check_experiments,
    'myrmex_bag': check_myrmex_bag,
    'posture_rerun': check_posture_rerun,
    'ros2': check_ros2,
    'python': check_python,
    'generate_urdf': lambda words: None,
}


def check_command(command: str) -> None:
    global _MENTION_ONLY  # noqa: PLW0603 - one flag for the parsers of this one check
    _MENTION_ONLY = command.startswith(MENTION)
    text = command.removeprefix(MENTION).split(' #', 1)[0].strip().rstrip('\\&').strip()
    while re.search(r'\[[^\[\]]*\]', text):  # a synopsis: [optional] parts are not shown
        text = re.sub(r'\s*\[[^\[\]]*\]', '', text)
    try:
        words = shlex.split(text)
    except ValueError:
        words = text.split()
    while words and (words[0] in ('scripts/rosenv', 'cd') or '=' in words[0]):
        words = words[2:] if words[0] == 'cd' else words[1:]
        if words[:1] == ['&&']:
            words = words[1:]
    if not words or words[0] not in CHECKERS:
        return
    CHECKERS[words[0]](words[1:])


@pytest.mark.parametrize(('where', 'command'), all_commands(),
                         ids=[f'{w} {c}'[:80] for w, c in all_commands()])
def test_command_shown_in_the_docs_is_valid(where: str, command: str) -> None:
    try:
        check_command(command)
    except AssertionError as exc:
        raise AssertionError(f'{where}: `{command}`: {exc}') from None


def test_the_docs_show_commands() -> None:
    shown = {c.split()[0] for _, c in all_commands()}
    assert {'make', 'ros2'} <= shown
    assert len(all_commands()) >= 20


@pytest.mark.parametrize('doc', DOCS, ids=[str(p.relative_to(REPO)) for p in DOCS])
def test_links_stay_inside_the_repository(doc: Path) -> None:
    text = doc.read_text(encoding='utf-8')
    assert not re.search(r'(?<![\w/])shared/', text), f'{doc.name} points at shared/'
    for target in re.findall(r'\]\(([^)#\s]+)(?:#[^)]*)?\)', text):
        if re.match(r'^[a-z]+://', target) or target.startswith('mailto:'):
            continue
        resolved = (doc.parent / target).resolve()
        assert resolved.is_relative_to(REPO), f'{doc.name} links outside the repo: {target}'
        assert resolved.exists(), f'{doc.name} links to a missing file: {target}'


def test_the_checker_catches_wrong_commands() -> None:
    """The wrong examples the old READMEs had are refused."""
    for wrong in ('scripts/rosenv myrmex_launch --scenario terrain_a',
                  'ros2 launch myrmex_bringup myrmex.launch.py scenario:=terrain_a',
                  'ros2 run myrmex_sim sim --ros-args -p scenario:=platform',
                  'ros2 run myrmex_control myrmex_launch',
                  'make experiments EXPERIMENT=no_such_experiment',
                  'myrmex_launch posture_controller:no_such_gain:=1.0',
                  'myrmex_bag rerun BAG'):
        with pytest.raises(AssertionError):
            check_command(wrong)
