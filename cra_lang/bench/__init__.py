"""Every benchmark of cra-lang, run by `cra bench NAME` (docs/benchmarks.md).

machine, env, cql, cdqn: against pyrewardmachines 1.1.1 (the optional extra `bench`);
emulating_rm: materialising Theorem 5's RM.  Each checks that its two sides agree (or do equal
work) before timing, and times through the one helper, `timing`.  pycrm's side lives in
pycrm_anbcn (the one LetterWorld machine port), pycrm_letterworld and pycrm_puckworld (its
examples around it); `common` holds the shared error, spec lookup and host record.  Modules
import their extras lazily, so importing this package costs nothing.
"""
