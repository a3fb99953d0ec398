"""Service answers that Fast DDS drops are sent again (see :func:`retrying_send`)."""

import threading
import warnings

# Fast DDS drops an answer when the client's response reader has not matched the server's
# writer within 100 ms (``failed to send response (timeout)``, a RuntimeWarning from rclpy),
# which happens when a client calls right after discovering the service on a busy machine.
# Nothing is written in that case, so sending again is safe.  ``catch_warnings`` swaps
# process-wide state, hence one lock around every send.
RESPONSE_ATTEMPTS = 20
_SEND_LOCK = threading.Lock()


def retrying_send(send, logger, attempts=RESPONSE_ATTEMPTS, sent=None, closing=None):
    """
    Wrap ``Service.send_response`` so that an answer dropped on a timeout is sent again.

    ``sent(response)``, when given, is called once the answer is out (or given up); while
    ``closing()`` is true (the node shuts down) an answer that cannot be sent is dropped
    quietly.
    """
    def send_response(response, header):
        try:
            _send(response, header)
        except Exception:  # noqa: BLE001 - re-raised unless the node is shutting down
            if closing is None or not closing():
                raise
        finally:
            if sent is not None:
                sent(response)

    def _send(response, header):
        for attempt in range(1, attempts + 1):
            with _SEND_LOCK, warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter('always')
                send(response, header)
            dropped = [w for w in caught if issubclass(w.category, RuntimeWarning)
                       and 'failed to send response' in str(w.message)]
            for w in caught:
                if w not in dropped:
                    warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
            if not dropped:
                if attempt > 1:
                    logger.info(f'answer sent on attempt {attempt} (the client had not '
                                'matched yet)')
                return
        logger.error(f'answer dropped after {attempts} attempts: {dropped[-1].message}')
    return send_response
