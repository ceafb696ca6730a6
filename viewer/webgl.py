"""Rendering per tab: the light scene for software WebGL, the full one on a GPU.

Every tab starts with the light scene: no environment map and no shadow maps, a key, a fill
and a hemisphere light tuned so that the mid-grey fuselage reads on viser's white background.
When a tab connects, a few lines of script read its WebGL renderer string
(``WEBGL_debug_renderer_info``) and leave it in the tab's localStorage, where the server reads it
(viser's ``client.local_storage``). A tab on a GPU then gets the full scene (the studio
environment map and a shadow-casting key light); a tab on a software renderer (SwiftShader,
llvmpipe, ... as headless Chromium or an ssh tunnel to a headless box has), or one whose renderer
cannot be read, keeps the light one. ``plain`` keeps it for every tab. Each tab says which it got
("rendering: ...") at the bottom of its panel.
"""
from __future__ import annotations

import threading

SOFTWARE_RENDERERS = ("swiftshader", "llvmpipe", "softpipe", "software", "basic render", "lavapipe")
RENDERER_KEY = "davi_webgl_renderer"
_VISER_PREFIX = "viser-user:"   # the viser client's namespace for client.local_storage keys
PROBE_TIMEOUT_S = 30.0
KEY_DIRECTION = (0.3, 0.6, -1.0)   # the key light shines down onto the side the camera sees (x aft, y right, z up)
PROBE_JS = f"""(function () {{
  let renderer = "unavailable";
  try {{
    const gl = document.createElement("canvas").getContext("webgl2")
      || document.createElement("canvas").getContext("webgl");
    if (gl) {{
      const info = gl.getExtension("WEBGL_debug_renderer_info");
      renderer = String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
      const lose = gl.getExtension("WEBGL_lose_context");
      if (lose) lose.loseContext();
    }}
  }} catch (e) {{ renderer = "unavailable: " + e; }}
  try {{ localStorage.setItem("{_VISER_PREFIX}{RENDERER_KEY}", renderer); }} catch (e) {{}}
}})();"""


def is_software(renderer: str | None) -> bool:
    """True for a software WebGL renderer and for one that could not be read (the safe choice)."""
    text = (renderer or "unavailable").lower()
    return text.startswith("unavailable") or any(name in text for name in SOFTWARE_RENDERERS)


class SceneLighting:
    """The server's lights (the light scene) and the per-tab probe that upgrades GPU tabs.

    ``renderers``: client id -> renderer string once probed; ``full``: ids of the tabs that got
    the full scene; ``software``: ids of the connected tabs on software WebGL (the animation runs
    slower while there is one: see ViewerApp).
    """

    def __init__(self, server, plain: bool = False):
        self.server, self.plain = server, plain
        self.renderers: dict[int, str] = {}
        self.full: set[int] = set()
        self.software: set[int] = set()
        self._stopped = threading.Event()
        scene = server.scene
        scene.configure_environment_map(None)
        scene.configure_default_lights(enabled=False)
        scene.add_light_hemisphere("/lights/sky", sky_color=(255, 255, 255), ground_color=(90, 90, 100),
                                   intensity=0.9)
        scene.add_light_directional("/lights/key", intensity=1.8, position=_from(*KEY_DIRECTION))
        scene.add_light_directional("/lights/fill", intensity=0.4, position=_from(-0.6, 0.4, -0.5))
        server.on_client_connect(self._on_connect)
        server.on_client_disconnect(lambda client: self.software.discard(client.client_id))

    def _on_connect(self, client) -> None:
        threading.Thread(target=self._probe, args=(client,), name=f"davi-view-webgl-{client.client_id}",
                         daemon=True).start()

    def _probe(self, client) -> None:
        from viser import _messages    # viser has no public call to run a script in one tab

        renderer = None
        try:
            client._websock_connection.queue_message(_messages.RunJavascriptMessage(source=PROBE_JS))
            renderer = client.local_storage.get_item(RENDERER_KEY, timeout=PROBE_TIMEOUT_S)
        except (RuntimeError, TimeoutError, AttributeError):
            pass
        if self._stopped.is_set():
            return
        self.renderers[client.client_id] = renderer or "unavailable"
        if is_software(renderer):
            self.software.add(client.client_id)
        full = not self.plain and not is_software(renderer)
        why = "--plain" if self.plain else f"WebGL renderer: {renderer or 'unavailable'}"
        try:
            if full:
                client.scene.configure_environment_map("studio", environment_intensity=0.25)
                client.scene.add_light_directional("/lights/shadow_key", intensity=0.5, cast_shadow=True,
                                                   position=_from(*KEY_DIRECTION))
                self.full.add(client.client_id)
            client.gui.add_markdown(f"rendering: {'full' if full else 'light'} scene ({why})")
        except RuntimeError:          # the tab closed meanwhile
            pass

    def stop(self) -> None:
        self._stopped.set()



def _from(x: float, y: float, z: float, distance: float = 50.0) -> tuple:
    """Position of a directional light shining along (x, y, z): three.js aims it at the origin."""
    norm = (x * x + y * y + z * z) ** 0.5
    return (-distance * x / norm, -distance * y / norm, -distance * z / norm)
