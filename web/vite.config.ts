import { defineConfig } from 'vite';
import { resolve } from 'node:path';

export default defineConfig({
  base: './',
  worker: { format: 'es' },
  server: { fs: { allow: ['..'] } },
  build: {
    target: 'es2022',
    outDir: 'dist',
    emptyOutDir: true,
    rollupOptions: {
      input: {
        index: resolve(__dirname, 'index.html'),
        'docs-example': resolve(__dirname, 'docs-example.html'),
        'smg-playground': resolve(__dirname, 'src/widget.ts'),
      },
      output: { entryFileNames: (c) => (c.name === 'smg-playground' ? 'smg-playground.js' : 'assets/[name]-[hash].js') },
      preserveEntrySignatures: 'exports-only',
    },
  },
});
