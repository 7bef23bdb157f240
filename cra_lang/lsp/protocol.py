"""pygls's language-server protocol, made to answer every request.

pygls turns each incoming message into its typed request while decoding the JSON; when the
params do not fit the method's type (`"textDocument": 5`) that raises before the request is
dispatched, the message is logged and dropped, and a client waiting for the answer waits
forever.  Here such a request is answered with InvalidParams (-32602), naming what did not
fit; a notification that does not fit has nobody to answer, so it is only logged.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

from cattrs import transform_error
from pygls.exceptions import JsonRpcException, JsonRpcInvalidParams
from pygls.protocol import LanguageServerProtocol

log = logging.getLogger(__name__)

MAX_REASONS = 3


@dataclass(frozen=True)
class Unfit:
    """A request whose params could not be read, kept until it can be answered."""

    id: int | str
    method: str
    reason: str
    jsonrpc: str = "2.0"


def _reason(exc: BaseException) -> str:
    """cattrs' account of what did not fit (`invalid value ... @ $.params.position`)."""
    cause = exc.__cause__ or exc
    try:
        reasons = transform_error(cause)  # type: ignore[arg-type]
    except Exception:
        reasons = [str(cause)]
    more = f" (and {len(reasons) - MAX_REASONS} more)" if len(reasons) > MAX_REASONS else ""
    return "; ".join(reasons[:MAX_REASONS]) + more


class CraProtocol(LanguageServerProtocol):
    """LanguageServerProtocol that answers requests with unreadable params."""

    def structure_message(self, data: dict[str, Any]) -> Any:
        try:
            return super().structure_message(data)
        except JsonRpcException as exc:
            msg_id, method = data.get("id"), data.get("method")
            if isinstance(msg_id, (int, str)) and not isinstance(msg_id, bool) \
                    and isinstance(method, str):
                return Unfit(msg_id, method, _reason(exc))
            log.warning("dropped a message that does not fit its method %r: %s", method,
                        _reason(exc))
            raise

    def handle_message(self, message: Any) -> None:
        if isinstance(message, Unfit):
            self._send_response(message.id, error=JsonRpcInvalidParams(
                f"invalid params for {message.method}: {message.reason}").to_response_error())
            return
        super().handle_message(message)
