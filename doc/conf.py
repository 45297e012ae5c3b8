# Copyright 2026 rdsr_model developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Sphinx configuration of the rdsr_model documentation (``sphinx-build -W doc out/doc``).

The references come from the code: the Python API page is written from the public names at each
build (``builder-inited``, into ``reference/generated/``, with the changelog copied from the
package's CHANGELOG.rst), the command line from its argparse
parsers; the ROS interface and the robot-description schema are written from their tables by
``python -m rdsr_model reference`` into ``reference/``, and test_cli fails when they drift.
"""

import inspect
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))     # escaped_parser, for the CLI page

from rdsr_model.resources import package_version  # noqa: E402

project = 'rdsr_model'
author = 'rdsr_model developers'
copyright = '2026, rdsr_model developers'      # noqa: A001 - Sphinx's name
version = release = package_version()
extensions = ['myst_parser', 'sphinx.ext.autodoc', 'sphinxarg.ext']
source_suffix = {'.rst': 'restructuredtext', '.md': 'markdown'}
# rosdoc2 wraps this site: beside it, its own index, a second copy of doc/ (user_docs) and the
# README and package files (standard_docs), whose pages the site has already.
exclude_patterns = ['_build', 'index.rst', 'user_docs', 'user_docs*.rst', 'standards.rst',
                    'standard_docs', '__readme_include.rst']
autodoc_member_order = 'bysource'
autodoc_typehints = 'description'
myst_heading_anchors = 3
html_theme = 'alabaster'

GENERATED = Path(__file__).resolve().parent / 'reference' / 'generated'


def api_reference() -> str:
    """Return the reST page of every public name of ``rdsr_model``, by layer."""
    import rdsr_model

    lines = ['Python API', '==========', '',
             'The flat API: ``from rdsr_model import <name>``. Each name lives in a layer '
             'package, given in its heading.', '']
    by_layer: dict[str, list[tuple[str, str]]] = {}
    for name, module in sorted(rdsr_model._API.items(), key=lambda item: item[1]):
        by_layer.setdefault(module.split('.')[0], []).append((name, module))
    for layer, names in by_layer.items():
        lines += [f'``rdsr_model.{layer}``', '-' * (len(layer) + 15), '']
        for name, module in names:
            value = getattr(rdsr_model, name)
            kind = ('autoclass' if inspect.isclass(value) else
                    'autofunction' if callable(value) else 'autodata')
            lines += [f'.. {kind}:: rdsr_model.{module}.{name}', '']
    return '\n'.join(lines)


def escaped_parser():
    """Return the CLI's parser, its help texts (plain text) escaped for reST."""
    import argparse

    from rdsr_model.cli.commands import build_parser

    def escape(parser):
        for action in parser._actions:
            if action.help:
                action.help = action.help.replace('*', r'\*').replace('|', r'\|')
            if isinstance(action, argparse._SubParsersAction):
                for sub in action.choices.values():
                    escape(sub)
        return parser

    return escape(build_parser())


def changelog(srcdir: Path) -> str:
    """
    Return the package's CHANGELOG.rst (one source of it), found from either build.

    sphinx-build runs this file where it is (the package root is its parent's parent);
    rosdoc2 runs a copy of it elsewhere, beside the standard documents it copies.
    """
    import rdsr_model

    installed = Path(rdsr_model.__file__).resolve().parent.parent
    for root in (ROOT, installed, srcdir / 'standard_docs'):
        if (root / 'CHANGELOG.rst').is_file():
            return (root / 'CHANGELOG.rst').read_text()
    raise FileNotFoundError('CHANGELOG.rst: not found beside the package or the documents')


def generate(app) -> None:
    """Write the generated pages: the API reference and the changelog."""
    GENERATED.mkdir(parents=True, exist_ok=True)
    (GENERATED / 'api.rst').write_text(api_reference())
    (GENERATED / 'changelog.rst').write_text(changelog(Path(app.srcdir)))


def setup(app):
    """Generate the API reference before the sources are read."""
    app.connect('builder-inited', generate)
