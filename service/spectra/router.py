"""Envelope-spectrum routes (JSON and PNG); FFTs and plotting run in worker threads."""

from __future__ import annotations

import uuid
from typing import Annotated

from fastapi import APIRouter, Depends, Query
from fastapi.responses import Response

from service.auth.deps import ReadPrincipal
from service.deps import SessionDep, SettingsDep
from service.routing import TransactionRoute
from service.spectra import service
from service.spectra.schemas import EnvelopeSpectrumRead

router = APIRouter(tags=["spectra"], route_class=TransactionRoute)


class SpectrumQuery:
    """Query parameters shared by the JSON and PNG forms."""

    def __init__(
        self,
        max_hz: Annotated[
            float | None,
            Query(gt=0, description="Highest frequency, Hz (default: past the highest marker)."),
        ] = None,
        band_low_hz: Annotated[
            float | None,
            Query(ge=0, description="Band start, Hz (default: the latest diagnosis's band)."),
        ] = None,
        band_high_hz: Annotated[
            float | None,
            Query(gt=0, description="Band end, Hz (default: the latest diagnosis's band)."),
        ] = None,
        harmonics: Annotated[
            int, Query(ge=1, le=20, description="Harmonics marked per fault frequency.")
        ] = 5,
        whiten: Annotated[
            bool, Query(description="Cepstral pre-whitening before demodulation.")
        ] = False,
    ) -> None:
        self.max_hz = max_hz
        self.band_low_hz = band_low_hz
        self.band_high_hz = band_high_hz
        self.harmonics = harmonics
        self.whiten = whiten


SpectrumQueryDep = Annotated[SpectrumQuery, Depends()]


def _spectrum(
    record_id: uuid.UUID,
    principal: ReadPrincipal,
    session: SessionDep,
    settings: SettingsDep,
    query: SpectrumQueryDep,
) -> service.RecordSpectrum:
    return service.record_spectrum(
        session,
        principal.org_id,
        record_id,
        settings=settings,
        band_low_hz=query.band_low_hz,
        band_high_hz=query.band_high_hz,
        max_hz=query.max_hz,
        harmonics=query.harmonics,
        whiten=query.whiten,
    )


SpectrumDep = Annotated[service.RecordSpectrum, Depends(_spectrum)]


@router.get(
    "/records/{record_id}/envelope-spectrum",
    response_model=EnvelopeSpectrumRead,
    summary="Envelope spectrum of a record",
)
def get_envelope_spectrum(spectrum: SpectrumDep) -> EnvelopeSpectrumRead:
    """Squared envelope spectrum (bounded length), fault frequencies and harmonics marked."""
    return service.spectrum_read(spectrum)


@router.get(
    "/records/{record_id}/envelope-spectrum.png",
    response_class=Response,
    responses={200: {"content": {"image/png": {}}, "description": "A PNG plot."}},
    summary="Envelope spectrum plot of a record",
)
def get_envelope_spectrum_png(spectrum: SpectrumDep) -> Response:
    """The envelope spectrum as a PNG plot with BPFO/BPFI/BSF/FTF cursors."""
    return Response(content=service.spectrum_png(spectrum), media_type="image/png")
