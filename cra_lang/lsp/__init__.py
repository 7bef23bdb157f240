"""The editor server (`cra lsp`): `language` (diagnostics, names, hover, definition, completion
over the language core, no protocol), `server` (pygls, the `lsp` extra), `protocol` (pygls's
protocol answering every request), `checks` (which version of a document is checked, when),
`worker` (checks and formats in child processes, killable), plus `textmate` (the
syntax-highlighting grammar in editors/, generated from the grammar's keywords).

A front end like `cli`: it imports only `lang` (and `extras`).
"""
