"""The one build step pyproject.toml cannot declare: the wheel carries the MEO grammar.

`grammar/meo.lark`, at the top of the repository, is the only copy kept in git. Building the
package (`pip install .`, `pip wheel .`, `python -m build`) copies it into the built tree as
`meojax/language/meo.lark`, where `meojax.language.parser` finds it when it runs outside a
checkout. In a checkout (an editable install) the parser reads `grammar/meo.lark` itself."""

from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

GRAMMAR = "grammar/meo.lark"
PACKAGED = ("meojax", "language", "meo.lark")


class BuildPyWithGrammar(build_py):
    """build_py, plus grammar/meo.lark copied to meojax/language/meo.lark in the build tree."""

    def run(self):
        super().run()
        if not self.editable_mode:  # an editable install reads the checkout's grammar/
            target = Path(self.build_lib, *PACKAGED)
            self.mkpath(str(target.parent))
            self.copy_file(GRAMMAR, str(target), preserve_mode=False)

    def get_outputs(self, include_bytecode=True):
        outputs = super().get_outputs(include_bytecode)
        return outputs if self.editable_mode else [*outputs, str(Path(self.build_lib, *PACKAGED))]


setup(cmdclass={"build_py": BuildPyWithGrammar})
