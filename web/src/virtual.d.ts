declare module 'virtual:phui-scenarios' {
  const scenarios: string[]; // file names in configs/scenarios ("<name>.json"), sorted
  export default scenarios;
}
