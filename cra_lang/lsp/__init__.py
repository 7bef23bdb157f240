"""The editor server (`cra lsp`): `language` (diagnostics, names, hover, definition, completion
over the language core, no protocol) and `server` (pygls, the `lsp` extra), plus `textmate`
(the syntax-highlighting grammar in editors/, generated from the grammar's keywords).

A front end like `cli`: it imports only `lang` (and `extras`).
"""
