# SPDX-License-Identifier: BSD-2-Clause
"""Formal proofs of the stream and bus blocks with SymbiYosys (``docs/formal.md``).

A harness per block (:mod:`.stream_jobs`, :mod:`.axil_job`) wraps the
component with ``Assume``/``Assert``/``Cover`` statements, :mod:`.sby`
emits it to RTLIL and runs a SymbiYosys job on it, :mod:`.jobs` lists the
proofs and ``python -m rtl.formal`` (``make formal``) runs them all.
"""
