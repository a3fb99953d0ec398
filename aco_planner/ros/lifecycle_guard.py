"""A lifecycle node's change_state service that answers every request."""


def guard_change_state(node):
    """
    Answer a transition that the current state does not have with success false.

    rclpy's change_state raises instead (RCLError: no transition matching it), which would
    leave the caller without an answer and end the executor's spin.
    """
    service = node._service_change_state
    inner = service.callback

    def change_state(request, response):
        try:
            return inner(request, response)
        except Exception as exc:  # noqa: BLE001 - a bad request never takes the node down
            node.get_logger().warning(
                f'change_state: transition {request.transition.id} '
                f'{request.transition.label!r} refused in state {node.state_label()}: {exc}')
            response.success = False
            return response
    service.callback = change_state
