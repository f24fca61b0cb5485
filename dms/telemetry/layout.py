"""The Foxglove layout shipped in ``configs/foxglove/mini-layout.json``, built with the Foxglove
SDK's own layout types (``foxglove.layouts``) so it stays valid for the app.

Left: the drives and the wellbeing as plots, the dominant motivation, the user's position and the
running action as state transitions, with, when identification is on, who is in front
(``/perception/identity.user``) and whom the loop decides for (``loop_user``). Right: the colour
camera with the detector's boxes drawn over it, and the latest ``/dms/state`` and
``/dms/q_update`` messages. Regenerate the file with
``python -m dms.telemetry.layout > configs/foxglove/mini-layout.json`` (a test checks it is current).
"""

from __future__ import annotations

import json
import sys

from dms.params import DmsParams


def build_layout(params: DmsParams | None = None) -> str:
    """The layout as JSON text, for the drives of ``params`` (the paper's by default)."""
    import foxglove.layouts as fl

    params = params if params is not None else DmsParams()
    drives = fl.PlotPanel(
        title="Drives",
        config=fl.PlotConfig(
            paths=[fl.PlotSeries(value=f"/dms/state.drives.{d.name}", label=d.name) for d in params.drives]
            + [fl.PlotSeries(value=f"/dms/state.motivations.{m}", label=f"{m} (motivation)", line_style="dashed")
               for m in params.motivations],  # fmt: skip
            show_legend=True,
            y_axis_label="drive",
        ),
    )
    wellbeing = fl.PlotPanel(
        title="Wellbeing",
        config=fl.PlotConfig(
            paths=[fl.PlotSeries(value="/dms/state.wellbeing_pct", label="wellbeing %")],
            min_y_value=0,
            max_y_value=100,
            y_axis_label="%",
        ),
    )
    states = fl.StateTransitionsPanel(
        title="State and action",
        config=fl.StateTransitionsConfig(
            paths=[
                fl.StateTransitionsSeries(value="/dms/state.dominant", label="dominant"),
                fl.StateTransitionsSeries(value="/dms/state.user", label="user"),
                fl.StateTransitionsSeries(value="/dms/state.action", label="action"),
                # identification on (``--identify``): who is in front, whom the loop decides for
                fl.StateTransitionsSeries(value="/perception/identity.user", label="in front"),
                fl.StateTransitionsSeries(value="/perception/identity.loop_user", label="deciding for"),
            ],
        ),
    )
    camera = fl.ImagePanel(
        title="Camera and detections",
        config=fl.ImageConfig(
            image_mode=fl.ImageModeConfig(
                image_topic="/camera/color",
                annotations={"/perception/detections": fl.ImageAnnotationSettings(visible=True)},
            ),
        ),
    )
    state_raw = fl.RawMessagesPanel(title="State", config=fl.RawMessagesConfig(topic_path="/dms/state"))
    q_raw = fl.RawMessagesPanel(title="Last Q update", config=fl.RawMessagesConfig(topic_path="/dms/q_update"))
    layout = fl.Layout(
        content=fl.SplitContainer(
            direction="row",
            items=[
                fl.SplitItem(
                    proportion=3,
                    content=fl.SplitContainer(
                        direction="column",
                        items=[
                            fl.SplitItem(proportion=2, content=drives),
                            fl.SplitItem(proportion=1, content=wellbeing),
                            fl.SplitItem(proportion=1, content=states),
                        ],
                    ),
                ),
                fl.SplitItem(
                    proportion=2,
                    content=fl.SplitContainer(
                        direction="column",
                        items=[
                            fl.SplitItem(proportion=2, content=camera),
                            fl.SplitItem(proportion=1, content=state_raw),
                            fl.SplitItem(proportion=1, content=q_raw),
                        ],
                    ),
                ),
            ],
        ),
    )
    return json.dumps(json.loads(layout.to_json()), indent=2) + "\n"


if __name__ == "__main__":
    sys.stdout.write(build_layout())
