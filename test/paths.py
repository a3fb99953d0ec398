"""Where the tests find the repository: its root, the bundled worlds, the shared data."""

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent        # the repository
WORLDS = ROOT / 'config' / 'worlds'
EXAMPLES = ROOT / 'msg_examples'
MOVINGAI = ROOT.parent / 'shared' / 'data' / 'movingai'
