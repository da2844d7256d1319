"""Test fixtures and fuzzers, for the project's tests and benchmarks (``tests/``, ``benchmarks/``) and for
anyone testing code built on mpeg4fa; see docs/testing.md.  Nothing in the library imports this package:
it ships in the wheel so that the tests, which run against the installed package, can use it.

=====================  ===================================================================================
module                 what it makes
=====================  ===================================================================================
``faces``              the D1 worked example's feature points (``D1_POINTS``), ``synthetic_face`` (a grid
                       face of any size, one FaceDefTables per FAP), and the scene builders re-exported
``scenes``             ``big_face_text``: VRML text of a large face scene (parser benchmarks)
``animations``         ``synthetic_animation`` / ``large_animation``: Animations for exporter tests
``heads``              ``synthetic_head``: a sphere head with a mouth slit (rendering without a model)
``fuzz_scene``         mutation fuzzing of the scene reader (seeds, ``mutate``, ``fuzz_once``)
``fuzz_fap``           mutation fuzzing of the ``.fap`` reader (``run``, ``check``)
``fuzz_fba``           mutation fuzzing of the FBA bitstream reader
``hostile``            hostile-input fuzzing across the readers (memory budget, slow inputs; issue #29)
=====================  ===================================================================================

The submodules are imported on use (``from mpeg4fa.testing.faces import synthetic_face``): importing this
package loads none of them.
"""
