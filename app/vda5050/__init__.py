"""The VDA 5050 master-control bridge (`agv-planner vda5050`): messages.py maps messages,
vehicle.py decides per vehicle, bridge.py runs it against the API and an MQTT broker."""
