"""Who operates one browser of the Viser view: an operator token entered in its panel, checked as the API checks it."""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import TYPE_CHECKING

import viser

from server.auth import authenticate

if TYPE_CHECKING:
    from server.lab import Lab

log = logging.getLogger("alan.viser")

READ_ONLY = (
    "**Read-only.** Enter your operator token to start runs, add goals and label "
    "(`alan operator add NAME` prints one; the first is in `$ALAN_DATA/operator-token`)."
)
EMPTY = "Not signed in: an operator token is required. Paste it in the *Token* box, then press *Sign in*."
REJECTED = "Sign-in refused: this token belongs to no operator. The token was not kept; the view stays read-only."
REVOKED = "Signed out: your token no longer belongs to an operator (revoked or rotated). The view is read-only."
LIMITED = ("Sign-in refused: too many failed sign-ins from {address} (this view and the API count them together). "
           "Try again in {seconds} s.")
LOOPBACK = ("127.0.0.1", "::1")

# Viser's text input has no password type; browsers mask an input with this CSS. The input's own id is
# Mantine's, but its label points at the handle's uuid, and both sit in one row.
MASK_STYLE = "<style>div:has(> div > p > label[for='{uuid}']) input {{ -webkit-text-security: disc; }}</style>"


class SignIn:
    """One browser's operator. ``operator_name`` holds who signed in; ``operator()`` checks the token
    again (with ``server.auth.authenticate``, what the API's ``OperatorDep`` runs) before every action,
    so a revoked token stops working at the next action. The token lives only in this object, never in
    the browser after sign-in, and a refused one is dropped at once.
    """

    def __init__(self, gui: viser.GuiApi, lab: Lab, on_change: Callable[[str | None], None],
                 address: Callable[[], str] = lambda: "unknown") -> None:
        self.lab = lab
        self.on_change = on_change
        self.address = address  # the browser's network address, what failed sign-ins are counted against
        self.operator_name: str | None = None
        self._token: str | None = None
        with gui.add_folder("Operator"):
            self.notice = gui.add_markdown(READ_ONLY)
            with gui.add_form(None) as form:
                self.token = gui.add_text("Token", "", hint="your operator token; it is checked by the lab and never shown")
                self.sign_in_button = gui.add_button("Sign in", icon=viser.Icon.LOGIN)
            self.sign_out_button = gui.add_button("Sign out", icon=viser.Icon.LOGOUT, visible=False)
            # A private attribute: viser offers no public way to address an input's DOM element.
            gui.add_html(MASK_STYLE.format(uuid=self.token._impl.uuid))

        @form.on_submit
        def _(_event: viser.GuiEvent) -> None:
            self.sign_in()

        @self.sign_in_button.on_click
        def _(_event: viser.GuiEvent) -> None:
            self.sign_in()

        @self.sign_out_button.on_click
        def _(_event: viser.GuiEvent) -> None:
            self.sign_out(READ_ONLY)

    def sign_in(self) -> str | None:
        """Check the typed token; on success this browser acts as its operator. Returns the operator's name."""
        token = self.token.value.strip()
        # The typed token leaves the browser's field whatever the verdict.
        self.token.value = ""
        if not token:
            self.notice.content = EMPTY
            return None
        # Failed sign-ins count against the browser's address in the lab's own limit, the one the API's
        # token checks use (10 in 60 s by default): past it, no token is even checked until they age out.
        address = self.address()
        wait = self.lab.failures.retry_after(address)
        if wait > 0:
            log.warning("a sign-in to the Viser view from %s was refused: too many failed sign-ins", address)
            self._set(None, None)
            self.notice.content = LIMITED.format(address=address, seconds=max(1, round(wait)))
            return None
        name = self._authenticate(token)
        if name is None:
            self.lab.failures.failed(address)
            log.warning("a sign-in to the Viser view from %s was refused (the token belongs to no operator)", address)
            self._set(None, None)
            self.notice.content = REJECTED
            return None
        self._set(name, token)
        self.notice.content = f"Signed in as **{name}**: runs, goals and labels are recorded as {name}."
        return name

    def sign_out(self, notice: str) -> None:
        self._set(None, None)
        self.notice.content = notice

    def operator(self) -> str | None:
        """The signed-in operator's name, checked again now; None (and signed out) when the token stopped working."""
        if self._token is None:
            return None
        name = self._authenticate(self._token)
        if name is None:
            self.sign_out(REVOKED)
        return name

    def _authenticate(self, token: str) -> str | None:
        with self.lab.read_sessions() as session:
            operator = authenticate(session, token)
            return None if operator is None else operator.name

    def _set(self, name: str | None, token: str | None) -> None:
        changed = name != self.operator_name
        self.operator_name, self._token = name, token
        self.token.visible = self.sign_in_button.visible = name is None
        self.sign_out_button.visible = name is not None
        if changed:
            self.on_change(name)


def client_address(client: viser.ClientHandle) -> str:
    """The address of the browser behind ``client``, as its websocket connection saw it; behind a reverse
    proxy on loopback, the address the proxy forwarded (the last ``X-Forwarded-For`` entry, as uvicorn
    trusts it from 127.0.0.1 for the API). "unknown" when viser does not say.

    Viser has no public accessor for a client's connection: this reads its websocket server's table of
    live connections (viser 1.1), and falls back to "unknown" (one shared budget) if that changes.
    """
    try:
        connection = client._viser_server._websock_server._live_connections[client.client_id]  # noqa: SLF001
        host = str(connection.remote_address[0])
        forwarded = connection.request.headers.get("X-Forwarded-For") if connection.request is not None else None
    except (AttributeError, KeyError, IndexError, TypeError):
        return "unknown"
    if forwarded and host in LOOPBACK:
        return forwarded.split(",")[-1].strip() or host
    return host
