"""The shipped sensor modules' promise that an answer depends on its query alone
(``@inputs_only``, sfxeh.sensing.purity): on every test and extractor, on no injector."""

from __future__ import annotations

from types import ModuleType

from sfxeh.sensing.purity import depends_on_inputs_only


def test_the_shipped_tests_and_extractors_make_the_promise(camera: ModuleType,
                                                           ultrasonics: ModuleType) -> None:
    for function in (camera.intensity_challenge, camera.diagnostic, camera.vertical_edges,
                     camera.red_region, ultrasonics.diagnostic, ultrasonics.echo_challenge,
                     ultrasonics.cornerness):
        assert depends_on_inputs_only(function), function.__name__
    for injector in (camera.dim_lights, camera.blank_frame, camera.freeze,
                     ultrasonics.stuck_transducer):
        assert not depends_on_inputs_only(injector), injector.__name__  # never cached
