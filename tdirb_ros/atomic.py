# Copyright 2026 The tdirb_ros authors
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

"""Write files atomically: into a hidden temporary beside the target, renamed on success."""

from contextlib import contextmanager
import os
from pathlib import Path


@contextmanager
def atomic_path(target: Path, suffix: str = ''):
    """
    Yield a temporary path beside ``target``; rename it onto ``target`` when the block ends.

    If the block raises, the temporary is removed and ``target`` is left as it was. ``suffix``
    keeps an extension on the temporary for writers that look at it (matplotlib's savefig).
    """
    target = Path(target)
    tmp = target.with_name(f'.{target.name}.{os.getpid()}.partial{suffix}')
    try:
        yield tmp
        os.replace(tmp, target)
    finally:
        tmp.unlink(missing_ok=True)
