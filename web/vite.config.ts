// Vite builds the page into web/dist (served by `phui serve --web web/dist`); Vitest runs
// the unit tests of the protocol client and the state (node environment, no browser).
import { readdirSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { defineConfig, type Plugin } from 'vitest/config';

// `virtual:phui-scenarios`: the shipped scenarios (configs/scenarios/*.json, names only),
// offered by the page's "load scenario" control. Read at build time.
function shippedScenarios(): Plugin {
  const id = 'virtual:phui-scenarios';
  const dir = fileURLToPath(new URL('../configs/scenarios/', import.meta.url));
  return {
    name: 'phui-scenarios',
    resolveId: (source) => (source === id ? '\0' + id : null),
    load(resolved) {
      if (resolved !== '\0' + id) return null;
      let files: string[] = [];
      try {
        files = readdirSync(dir).filter((f) => f.endsWith('.json')).sort();
      } catch {
        files = [];
      }
      this.addWatchFile(dir);
      // file names: `phui serve` resolves `world load` scenarios inside its scenario
      // directories (configs/scenarios, and the directory of --scenario)
      return `export default ${JSON.stringify(files)};`;
    },
  };
}

export default defineConfig({
  base: './', // relative asset URLs: the page works from any path the server mounts it on
  plugins: [shippedScenarios()],
  build: {
    outDir: 'dist',
    emptyOutDir: true,
    target: 'es2022',
    chunkSizeWarningLimit: 1500, // three.js is one big chunk; fine for a local tool
  },
  test: {
    include: ['tests/unit/**/*.test.ts'],
    environment: 'node',
  },
});
