// Tokenize lines with vscode-textmate and vscode-oniguruma (VS Code's own TextMate engine), to
// check tests/lsp/tmengine.py against it.  Reads {"grammar": ..., "lines": [...]} on standard
// input; writes, per line, each character's scopes (the root scope left out), as JSON.
// Run by tests/lsp/test_textmate.py when node finds both packages (e.g. through NODE_PATH).
"use strict";
const fs = require("fs");
const path = require("path");
const vsctm = require("vscode-textmate");
const oniguruma = require("vscode-oniguruma");

const input = JSON.parse(fs.readFileSync(0, "utf8"));
const wasm = fs.readFileSync(path.join(path.dirname(require.resolve("vscode-oniguruma")),
                                       "onig.wasm")).buffer;
const registry = new vsctm.Registry({
  onigLib: oniguruma.loadWASM(wasm).then(() => ({
    createOnigScanner: (patterns) => new oniguruma.OnigScanner(patterns),
    createOnigString: (s) => new oniguruma.OnigString(s),
  })),
  loadGrammar: async (scope) => scope === input.grammar.scopeName
    ? vsctm.parseRawGrammar(JSON.stringify(input.grammar), "grammar.json") : null,
});

registry.loadGrammar(input.grammar.scopeName).then((grammar) => {
  let stack = vsctm.INITIAL;
  const out = input.lines.map((line) => {
    const result = grammar.tokenizeLine(line, stack);
    stack = result.ruleStack;
    const chars = [];
    for (const t of result.tokens) {
      for (let i = t.startIndex; i < Math.min(t.endIndex, line.length); i++) {
        chars.push(t.scopes.slice(1));
      }
    }
    return chars;
  });
  process.stdout.write(JSON.stringify(out));
});
