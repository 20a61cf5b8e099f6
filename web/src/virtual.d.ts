declare module 'virtual:phui-scenarios' {
  const scenarios: string[]; // "configs/scenarios/<name>.json", sorted
  export default scenarios;
}
