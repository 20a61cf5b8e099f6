// What the UI panels need from the application (ui/app.ts), so panels do not depend on
// each other or on how the app is wired.
import type { PhuiClient } from '../protocol/client';
import type { OkReply, Request, VehicleDescription } from '../protocol/messages';
import type { SceneView } from '../scene/scene_view';
import type { LiveModel } from '../state/world_model';
import type { Feedback } from './dom';

export interface PushSettings {
  force_N: number;
  duration_s: number;
  impact_speed_mps: number;
  angle_rad: number; // last clicked ring angle (impact / push-at-angle buttons)
  follow: boolean; // the hand keeps pushing the same ring point while the vehicle moves
}

export interface AppApi {
  readonly client: PhuiClient;
  readonly model: LiveModel;
  readonly scene: SceneView;
  readonly push: PushSettings;
  // Sends a control/observation request; a refusal is shown in `fb` (and logged), the
  // reply (or null on refusal) is returned.
  send(source: string, req: Request, fb: Feedback | null): Promise<OkReply | null>;
  select(name: string | null): void;
  selected(): string | null; // of the live world or the replayed run
  vehicles(): VehicleDescription[]; // idem
  // every hand pushing `vehicle` lets go (operator hand at ring angle `angle_rad`)
  letGo(vehicle: string, angle_rad: number, fb: Feedback | null): Promise<void>;
  setPlotWindow(s: number): void;
  mode(): 'live' | 'replay';
  canControl(): boolean;
}
