// Third-party virtual AGVs for the VDA 5050 bridge's tests: vda-5050-lib's AgvController
// driven by its VirtualAgvAdapter, one per entry of the JSON config given as argv[2]:
//   {"broker": "mqtt://127.0.0.1:PORT", "interfaceName": "uagv", "tickRate": 20,
//    "agvs": [{"manufacturer", "serialNumber", "mapId", "x", "y", "theta", "lastNodeId",
//              "speed", "spread"}]}
// `spread` 0.3: each edge is driven at a random speed within ±30 % of `speed`.
// Prints "ready" once every vehicle is connected; stops them cleanly on SIGTERM/SIGINT
// (they publish OFFLINE), so the tests see the library's own behaviour end to end.
import { readFileSync } from "node:fs";
import { AgvController, VirtualAgvAdapter } from "vda-5050-lib";

const config = JSON.parse(readFileSync(process.argv[2], "utf8"));
const controllers = [];
for (const agv of config.agvs) {
    const speed = agv.speed ?? 1.0;
    const spread = agv.spread ?? 0.0;
    const adapter = {
        initialPosition: { mapId: agv.mapId, x: agv.x, y: agv.y, theta: agv.theta ?? 0,
                           lastNodeId: String(agv.lastNodeId) },
        tickRate: config.tickRate ?? 20,
        timeLapse: config.timeLapse ?? 1,
    };
    if (spread > 0) {
        adapter.vehicleSpeedDistribution = () =>
            [speed * (1 + spread * (2 * Math.random() - 1)), speed];
    } else {
        adapter.vehicleSpeed = speed;
    }
    const controller = new AgvController(
        { manufacturer: agv.manufacturer, serialNumber: agv.serialNumber },
        { interfaceName: config.interfaceName ?? "uagv", vdaVersion: "2.0.0",
          transport: { brokerUrl: config.broker, reconnectPeriod: 500 } },
        { agvAdapterType: VirtualAgvAdapter,
          publishStateInterval: config.publishStateInterval ?? 30000,
          publishVisualizationInterval: config.publishVisualizationInterval ?? 1000 },
        adapter);
    controllers.push(controller);
}
await Promise.all(controllers.map((c) => c.start()));
console.log("ready");

let stopping = false;
async function stop() {
    if (stopping) return;
    stopping = true;
    await Promise.all(controllers.map((c) => c.stop().catch(() => undefined)));
    process.exit(0);
}
process.on("SIGTERM", stop);
process.on("SIGINT", stop);
