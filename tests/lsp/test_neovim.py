"""The Neovim setup of editors/README.md, run as written in a real headless Neovim (any version
from 0.7, Debian 12's 0.7.2 included): a `.cra` file gets the `cra` filetype, the server
starts, its diagnostics are those of `cra check`, and formatting gives `cra fmt`'s text.
Skipped where `nvim` is not installed (scripts/system_packages.sh installs Debian's)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("pygls")

from cra_lang.lang.fmt import format_text
from cra_lang.lsp.language import diagnostics

ROOT = Path(__file__).resolve().parents[2]
NVIM = shutil.which("nvim")

WAIT = """
-- wait for the server's diagnostics, print them, format through the server, print the buffer
local ok = vim.bo.filetype == "cra"
  and vim.wait(60000, function() return #vim.diagnostic.get(0) > 0 end, 50)
for _, d in ipairs(vim.diagnostic.get(0)) do
  io.stdout:write(string.format("diagnostic %d:%d %s\\n", d.lnum, d.col, d.message))
end
if vim.lsp.buf.format then vim.lsp.buf.format({ timeout_ms = 60000 })
else vim.lsp.buf.formatting_sync(nil, 60000) end
for _, line in ipairs(vim.api.nvim_buf_get_lines(0, 0, -1, false)) do
  io.stdout:write("buffer| " .. line .. "\\n")
end
io.stdout:write("filetype " .. vim.bo.filetype .. " diagnostics " .. tostring(ok) .. "\\n")
io.stdout:write(vim.fn.execute("messages") .. "\\n")
vim.cmd("qa!")
"""


def _recipe() -> str:
    """The Lua block of the Neovim section of editors/README.md."""
    text = (ROOT / "editors" / "README.md").read_text(encoding="utf-8")
    section = text.split("\n## Neovim", 1)[1].split("\n## ", 1)[0]
    (block,) = re.findall(r"```lua\n(.*?)```", section, flags=re.S)
    return block


@pytest.mark.slow
@pytest.mark.skipif(NVIM is None, reason="needs nvim (Debian: apt-get install neovim)")
def test_the_documented_neovim_setup(tmp_path: Path):
    bin_dir, home = tmp_path / "bin", tmp_path / "home"
    bin_dir.mkdir()
    home.mkdir()
    cra = bin_dir / "cra"  # `cra` as an installed console script would be
    cra.write_text(f'#!/bin/sh\nexec "{sys.executable}" -m cra_lang.cli "$@"\n')
    cra.chmod(0o755)
    (tmp_path / "init.lua").write_text(_recipe())
    (tmp_path / "wait.lua").write_text(WAIT)
    text = "states s0\nstart  s0\naccept done\ns0->dnoe on true\n"
    spec = tmp_path / "task.cra"
    spec.write_text(text)
    env = {**os.environ, "PATH": f"{bin_dir}{os.pathsep}{os.environ['PATH']}",
           "PYTHONPATH": str(ROOT), "HOME": str(home), "XDG_CONFIG_HOME": str(home),
           "XDG_DATA_HOME": str(home), "XDG_STATE_HOME": str(home)}
    out = subprocess.run([NVIM, "--headless", "-u", "init.lua", "task.cra",
                          "+luafile wait.lua"], cwd=tmp_path, env=env, capture_output=True,
                         text=True, timeout=180, check=False).stdout
    assert "filetype cra diagnostics true" in out, out
    got = sorted(line for line in out.splitlines() if line.startswith("diagnostic "))
    _spec, expected = diagnostics(text, str(spec))
    assert got == sorted(f"diagnostic {d.location.line - 1}:{d.location.column - 1} "
                         f"{d.message}" for d in expected)
    buffer = [line[len("buffer| "):] for line in out.splitlines() if line.startswith("buffer| ")]
    assert "\n".join(buffer) + "\n" == format_text(text)
